use crate::cli::ValidateArgs;
use aigd::dataset::validate::validate;

/// Ok(true) when the dataset holds; Ok(false) (exit 1) with every violation listed otherwise.
pub fn run(a: &ValidateArgs) -> anyhow::Result<bool> {
    let r = validate(&a.dataset_dir)?;
    if a.json {
        super::emit(&serde_json::to_string(&r)?)?;
        return Ok(r.ok);
    }
    let c = &r.checked;
    if r.ok {
        super::emit(&format!(
            "ok: {} files, {} examples, {} frames, {} MCAP files ({} messages) agree with the manifest",
            c.files, c.examples, c.frames, c.mcap_files, c.mcap_messages
        ))?;
    } else {
        for v in &r.violations {
            let mut at = v.file.clone();
            if let Some(row) = v.row {
                at.push_str(&format!(": row {row}"));
            }
            if let Some(s) = &v.scene {
                at.push_str(&format!(" (scene {s:?})"));
            }
            eprintln!("{at}: {}", v.problem);
        }
        eprintln!(
            "{} violation(s) in {}",
            r.violations.len(),
            a.dataset_dir.display()
        );
    }
    Ok(r.ok)
}
