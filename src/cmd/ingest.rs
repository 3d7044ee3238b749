use crate::cli::IngestArgs;
use aigd::ingest::{in_shard, ingest_session, IngestOptions, IngestReport};
use aigd::shard::Shard;
use aigd::video::{Fit, SampleOptions};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

pub fn run(a: &IngestArgs) -> anyhow::Result<bool> {
    let shard = match (a.shard, a.shard_from_env) {
        (Some(s), _) => Some(s),
        (None, true) => Some(
            Shard::from_env(|k| std::env::var(k).ok(), a.shard_count)
                .map_err(|e| anyhow::anyhow!("--shard-from-env: {e}"))?,
        ),
        (None, false) => None,
    };
    let sessions: Vec<PathBuf> = match &shard {
        None => a.sessions.clone(),
        Some(s) => {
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
    };
    let opts = IngestOptions {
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
    };
    if a.video_start_correction.is_some() && a.sessions.len() != 1 {
        anyhow::bail!(
            "--video-start-correction is one session's correction: give exactly one session, not {}",
            a.sessions.len()
        );
    }
    let jobs = a.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(sessions.len() as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} sessions {elapsed} {msg}").unwrap(),
    );

    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<IngestReport, String>>>> =
        Mutex::new(vec![None; sessions.len()]);
    std::thread::scope(|s| {
        for _ in 0..jobs.min(sessions.len()).max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(dir) = sessions.get(i) else { break };
                bar.set_message(dir.display().to_string());
                let r = ingest_session(dir, &a.out_dir, &opts, a.force).map_err(|e| e.to_string());
                bar.suspend(|| match &r {
                    Ok(rep) => {
                        for w in &rep.warnings {
                            eprintln!("warning: {}: {w}", rep.session_id);
                        }
                    }
                    Err(e) => eprintln!("error: {e}"),
                });
                results.lock().unwrap()[i] = Some(r);
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();

    let results: Vec<_> = results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.expect("every session ran"))
        .collect();
    let failed = results.iter().filter(|r| r.is_err()).count();
    if a.json {
        let reports: Vec<_> = results
            .iter()
            .zip(&sessions)
            .map(|(r, dir)| match r {
                Ok(rep) => serde_json::to_value(rep).unwrap(),
                Err(e) => json!({ "session_dir": dir, "status": "error", "error": e }),
            })
            .collect();
        super::emit(&json!({ "sessions": reports, "failed": failed, "shard": shard, "given": a.sessions.len() }).to_string())?;
    } else {
        for r in results.iter().flatten() {
            super::emit(&format!(
                "{}: {} {} frames{} ({} outside coverage, {} without video, {} video frames without labels) -> {}",
                r.session_id,
                r.status,
                r.frames,
                if r.has_video { " with video" } else { ", no video" },
                r.dropped_outside_coverage,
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
