use crate::cli::StatsArgs;
use aigd::dataset::stats::{plot, stats, table};
use aigd::write::atomic::write_atomic;

pub fn run(a: &StatsArgs) -> anyhow::Result<()> {
    let s = stats(&a.dataset_dir)?;
    if let Some(p) = &a.plot {
        let img = plot(&s);
        write_atomic(p, a.force, |w| {
            img.write_to(w, image::ImageFormat::Png)
                .map_err(|e| aigd::Error::write(p, e))
        })?;
    }
    if a.json {
        super::emit(&serde_json::to_string(&s)?)
    } else {
        super::emit(table(&s).trim_end())
    }
}
