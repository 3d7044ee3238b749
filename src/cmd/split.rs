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
        let summary = serde_json::json!({
            "dataset": a.out_dir, "splits": m.splits, "ratios": m.ratios,
            "dropped": m.dropped, "excluded": m.excluded, "files": m.files.len(),
            "warnings": report.warnings,
        });
        return super::emit(&summary.to_string());
    }
    let mut lines = vec![format!(
        "{} sessions, {} scenes -> {}",
        m.sessions.len(),
        m.scenes.len(),
        a.out_dir.display()
    )];
    for (split, s) in &m.splits {
        lines.push(format!(
            "{split:<5} {:>8} examples {:>8} frames {:>4} sessions  LEFT {} RIGHT {} FRONT {} multi {} relabelled {}",
            s.examples, s.frames, s.sessions, s.classes.left, s.classes.right, s.classes.front,
            s.classes.multi, s.relabeled
        ));
    }
    for (env, r) in &m.ratios {
        let pct = |v: [f64; 3]| {
            format!(
                "{:.1}/{:.1}/{:.1}",
                v[0] * 100.0,
                v[1] * 100.0,
                v[2] * 100.0
            )
        };
        let best = match (r.best, r.best_is_exact) {
            (Some(b), true) => format!("best achievable {} (±{:.2} pp)", pct(b), r.best_max_dev_pp),
            _ => format!(
                "best achievable ±{:.2} pp or worse (lower bound)",
                r.best_max_dev_pp
            ),
        };
        lines.push(format!(
            "{env}: {} groups, {} search: achieved {} % (±{:.2} pp from 60/20/20); {best}",
            r.groups,
            r.method,
            pct(r.achieved),
            r.achieved_max_dev_pp
        ));
    }
    lines.push(format!(
        "dropped: {} frames without {} frames of context{}",
        m.dropped.no_context,
        m.params.context_frames,
        if m.dropped.sessions_without_video.is_empty() {
            String::new()
        } else {
            format!(
                "; {} sessions without video",
                m.dropped.sessions_without_video.len()
            )
        }
    ));
    if !m.excluded.is_empty() {
        let ids: Vec<String> = m
            .excluded
            .iter()
            .map(|e| format!("{} ({})", e.session_id, e.verdict))
            .collect();
        lines.push(format!(
            "excluded by verdict: {} sessions: {}",
            m.excluded.len(),
            ids.join(", ")
        ));
    }
    super::emit(&lines.join("\n"))
}
