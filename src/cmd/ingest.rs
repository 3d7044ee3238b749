use crate::cli::IngestArgs;
use aigd::ingest::{in_shard, ingest_all, IngestOptions, IngestReport, Progress};
use aigd::shard::Shard;
use aigd::video::{Fit, SampleOptions};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use std::io::IsTerminal;
use std::path::PathBuf;

pub fn run(a: &IngestArgs) -> anyhow::Result<bool> {
    if a.video_start_correction.is_some() && a.sessions.len() != 1 {
        anyhow::bail!(
            "--video-start-correction is one session's correction: give exactly one session, not {}",
            a.sessions.len()
        );
    }
    let shard = shard(a)?;
    let sessions = sessions(a, shard.as_ref());
    let opts = options(a, shard);
    let jobs = a.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let bar = bar(sessions.len());
    let results = ingest_all(&sessions, &a.out_dir, &opts, a.force, jobs, &|p| match p {
        Progress::Started(dir) => bar.set_message(dir.display().to_string()),
        Progress::Finished(_, r) => {
            bar.suspend(|| match r {
                Ok(rep) => {
                    for w in &rep.warnings {
                        eprintln!("warning: {}: {w}", rep.session_id);
                    }
                }
                Err(e) => eprintln!("error: {e}"),
            });
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    report(a, &sessions, &results, shard)
}

/// The shard to take: `--shard`, or resolved from the environment by `--shard-from-env`.
fn shard(a: &IngestArgs) -> anyhow::Result<Option<Shard>> {
    Ok(match (a.shard, a.shard_from_env) {
        (Some(s), _) => Some(s),
        (None, true) => Some(
            Shard::from_env(|k| std::env::var(k).ok(), a.shard_count)
                .map_err(|e| anyhow::anyhow!("--shard-from-env: {e}"))?,
        ),
        (None, false) => None,
    })
}

/// The sessions given, or those of the shard, saying on stderr which shard took how many.
fn sessions(a: &IngestArgs, shard: Option<&Shard>) -> Vec<PathBuf> {
    let Some(s) = shard else {
        return a.sessions.clone();
    };
    let taken: Vec<PathBuf> = a
        .sessions
        .iter()
        .filter(|d| in_shard(d, Some(s)))
        .cloned()
        .collect();
    eprintln!(
        "aigd ingest: {}: {} of {} sessions",
        s.describe(),
        taken.len(),
        a.sessions.len()
    );
    taken
}

fn options(a: &IngestArgs, shard: Option<Shard>) -> IngestOptions {
    IngestOptions {
        label: a.params.options(),
        checks: a.params.checks(),
        video: SampleOptions {
            fit: if a.crop { Fit::Crop } else { Fit::Squash },
            decode: a.decode.into(),
            ..SampleOptions::default()
        },
        qa: a.qa.limits(),
        video_start_correction_s: a.video_start_correction.unwrap_or(0.0),
        no_sync: a.no_sync,
        shard,
        ..IngestOptions::default()
    }
}

/// A progress bar on a terminal, hidden otherwise.
fn bar(sessions: usize) -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(sessions as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} sessions {elapsed} {msg}").unwrap(),
    );
    bar
}

/// One JSON object, or a line per session done; true when none failed.
fn report(
    a: &IngestArgs,
    sessions: &[PathBuf],
    results: &[aigd::Result<IngestReport>],
    shard: Option<Shard>,
) -> anyhow::Result<bool> {
    let failed = results.iter().filter(|r| r.is_err()).count();
    if a.json {
        let reports: Vec<_> = results
            .iter()
            .zip(sessions)
            .map(|(r, dir)| match r {
                Ok(rep) => serde_json::to_value(rep).unwrap(),
                Err(e) => {
                    json!({ "session_dir": dir, "status": "error", "error": e.to_string(), "detail": e.to_json() })
                }
            })
            .collect();
        super::emit(&json!({ "sessions": reports, "failed": failed, "shard": shard, "given": a.sessions.len() }).to_string())?;
    } else {
        for r in results.iter().flatten() {
            super::emit(&format!(
                "{}: {} {} frames{} ({} outside coverage, {}{} without video, {} video frames without labels) -> {}",
                r.session_id,
                r.status,
                r.frames,
                if r.has_video { " with video" } else { ", no video" },
                r.dropped_outside_coverage,
                if r.dropped_handling > 0 {
                    format!("{} of the handling, ", r.dropped_handling)
                } else {
                    String::new()
                },
                r.dropped_no_video,
                r.dropped_no_sensors,
                r.out_dir.display()
            ))?;
        }
        if failed > 0 {
            eprintln!("{failed} of {} sessions failed", results.len());
        }
    }
    Ok(failed == 0)
}
