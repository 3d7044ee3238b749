use crate::cli::{ExcludeArg, GroupArg, SplitArgs};
use aigd::dataset::build::{split_dataset, SplitOptions};
use aigd::dataset::Grouping;
use aigd::quality::Verdict;

pub fn run(a: &SplitArgs) -> anyhow::Result<()> {
    let dirs: Vec<_> = aigd::work::label_files(&a.work_dirs)?
        .into_iter()
        .map(|f| f.parent().map(|p| p.to_path_buf()).unwrap_or_default())
        .collect();
    let jobs = a.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let o = SplitOptions {
        seed: a.seed,
        group: match a.group {
            GroupArg::Scene => Grouping::Scene,
            GroupArg::Session => Grouping::Session,
        },
        pad: a.pad,
        force: a.force,
        jobs,
        assign: a.assign.clone(),
        exclude_verdict: match a.exclude_verdict {
            ExcludeArg::None => None,
            ExcludeArg::Reject => Some(Verdict::Reject),
            ExcludeArg::Review => Some(Verdict::Review),
        },
    };
    let report = split_dataset(&dirs, &a.out_dir, &o)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let m = &report.manifest;
    if a.json {
        let (warnings, warning_details) = aigd::warning::json_pair(&report.warnings);
        let summary = serde_json::json!({
            "dataset": a.out_dir, "splits": m.splits, "ratios": m.ratios,
            "dropped": m.dropped, "excluded": m.excluded, "files": m.files.len(),
            "warnings": warnings, "warning_details": warning_details,
        });
        return super::emit(&summary.to_string());
    }
    super::emit(&m.summary(&a.out_dir).join("\n"))
}
