use crate::cli::ReviewArgs;
use aigd::labels::turns::turn_events;
use aigd::review::{index_html, page_turn, sheet};
use aigd::write::parquet::{read_frame_pngs, read_labels};
use anyhow::{bail, Context};
use std::collections::HashMap;
use std::io::Cursor;

pub fn run(a: &ReviewArgs) -> anyhow::Result<()> {
    if a.out_dir.exists() && !a.force {
        bail!(
            "{}: already exists; pass --force to overwrite it",
            a.out_dir.display()
        );
    }
    let parent = a
        .out_dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(parent)?;
    let name = a
        .out_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| -> anyhow::Result<usize> {
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp)?;
        let mut all = Vec::new();
        for f in super::turns::label_files(&a.work_dirs)? {
            let (id, frames, meta) = read_labels(&f)?;
            let fps = meta["params"]["fps"].as_f64().unwrap_or(2.0);
            let w = meta["params"]["window_s"].as_f64().unwrap_or(0.5);
            let events = turn_events(&id, &frames, fps, w);
            let frames_path = f.with_file_name("frames.parquet");
            let mut pictures = HashMap::new();
            if frames_path.is_file() {
                for (k, png) in read_frame_pngs(&frames_path)? {
                    let img = image::load_from_memory(&png)
                        .with_context(|| {
                            format!("{}: frame {k} is not a PNG", frames_path.display())
                        })?
                        .into_luma8();
                    pictures.insert(k, img);
                }
            }
            for e in &events {
                let img = sheet(e, &frames, &pictures, fps);
                let mut bytes = Vec::new();
                img.write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)?;
                std::fs::write(tmp.join(format!("{}.png", e.turn_id)), bytes)?;
                all.push(page_turn(e, &frames, fps, a.window));
            }
        }
        std::fs::write(tmp.join("index.html"), index_html(&all, a.window))?;
        if a.out_dir.exists() {
            std::fs::remove_dir_all(&a.out_dir)?;
        }
        std::fs::rename(&tmp, &a.out_dir)?;
        Ok(all.len())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    let n = result?;
    super::emit(&format!(
        "{n} turn sheets -> {}",
        a.out_dir.join("index.html").display()
    ))
}
