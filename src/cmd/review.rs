use crate::cli::ReviewArgs;
use aigd::labels::turns::turn_events;
use aigd::review::{index_html, page_turn, sheet};
use aigd::work::{frames::read_frame_pngs, labels::read_labels};
use aigd::write::atomic::DirWriter;
use aigd::Error;
use anyhow::Context;
use std::collections::HashMap;
use std::io::Cursor;

pub fn run(a: &ReviewArgs) -> anyhow::Result<()> {
    let out = DirWriter::create(&a.out_dir, a.force)?;
    let mut all = Vec::new();
    for f in aigd::work::label_files(&a.work_dirs)? {
        let (id, frames, meta) = read_labels(&f)?;
        let rec = aigd::work::LabelRecord::from_metadata(&f, &meta)?;
        let (fps, w) = (rec.fps, rec.window_s);
        let events = turn_events(&id, &frames, fps, w);
        let frames_path = f.with_file_name("frames.parquet");
        let mut pictures = HashMap::new();
        if frames_path.is_file() {
            for (k, png) in read_frame_pngs(&frames_path)? {
                let img = image::load_from_memory(&png)
                    .with_context(|| format!("{}: frame {k} is not a PNG", frames_path.display()))?
                    .into_luma8();
                pictures.insert(k, img);
            }
        }
        for e in &events {
            let img = sheet(e, &frames, &pictures, fps);
            let mut bytes = Vec::new();
            img.write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)?;
            let p = out.path().join(format!("{}.png", e.turn_id));
            std::fs::write(&p, bytes).map_err(|e| Error::io(&p, e))?;
            all.push(page_turn(e, &frames, fps, a.window));
        }
    }
    let p = out.path().join("index.html");
    std::fs::write(&p, index_html(&all, a.window)).map_err(|e| Error::io(&p, e))?;
    out.commit()?;
    super::emit(&format!(
        "{} turn sheets -> {}",
        all.len(),
        a.out_dir.join("index.html").display()
    ))
}
