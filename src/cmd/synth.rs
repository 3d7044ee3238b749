use crate::cli::{MountArg, SynthArgs};
use aigd::synth::{files, generate, Mount, SynthParams};
use aigd::write::session::{write_session_dir, SessionFile};
use serde_json::json;

fn params(a: &SynthArgs, k: u32) -> SynthParams {
    SynthParams {
        seed: a.seed + k as u64,
        rate_hz: a.rate_hz,
        duration_s: a.duration_s,
        heading0_deg: a.heading0_deg,
        mount: match a.mount {
            MountArg::Chest => Mount::Chest,
            MountArg::Flat => Mount::Flat,
            MountArg::Hand => Mount::Hand,
            MountArg::Pocket => Mount::Pocket,
            MountArg::Swing => Mount::Swing,
        },
        tilt_deg: a.tilt_deg,
        sway_deg: a.sway_deg,
        step_hz: a.step_hz,
        noise: a.noise,
        hard_iron: !a.no_hard_iron,
        disturbances: !a.no_disturbances,
        grid_offset_s: if a.video { a.video_offset } else { 0.0 },
        outdoor: a.environment == aigd::session::Environment::Outdoor,
        handling_s: a.handling_s,
        ..SynthParams::default()
    }
}

pub fn run(a: &SynthArgs) -> anyhow::Result<()> {
    let mut written = Vec::new();
    for k in 0..a.count {
        let p = params(a, k);
        let id = files::session_id(&p);
        let s = generate(&p);
        let at = files::Placement {
            scene: &a.scene,
            environment: a.environment,
            video_offset_s: a.video.then_some(a.video_offset),
        };
        let mut session_files = files::files(&p, &s);
        if a.video {
            session_files.push(SessionFile {
                name: "clip.mp4".into(),
                bytes: test_video(a, &id, &s, &p)?,
            });
        }
        let dir = a.out_dir.join(&id);
        write_session_dir(&dir, a.force, &files::meta(&p, &at), &session_files)?;
        let (rows, turns, frames) = (s.rows.len(), s.turns.len(), s.truth.len());
        written.push(
            json!({ "session_id": id, "dir": dir, "rows": rows, "turns": turns, "frames": frames }),
        );
    }
    if a.json {
        return super::emit(&json!({ "sessions": written }).to_string());
    }
    for w in &written {
        let text = |k: &str| w[k].as_str().unwrap_or_default().to_string();
        let (id, dir) = (text("session_id"), text("dir"));
        let (rows, turns, frames) = (&w["rows"], &w["turns"], &w["frames"]);
        super::emit(&format!(
            "{id}: {rows} rows, {turns} turns, {frames} expected frames -> {dir}"
        ))?;
    }
    Ok(())
}

/// Encodes the test-pattern video to a temporary file and returns its bytes.
fn test_video(
    a: &SynthArgs,
    id: &str,
    s: &aigd::synth::Synthetic,
    p: &SynthParams,
) -> anyhow::Result<Vec<u8>> {
    let duration_s = (a.duration_s - a.video_offset.max(0.0)).max(1.0);
    let frame_s = a.video_fps.1 as f64 / a.video_fps.0 as f64;
    let pan = a.video_pan.then(|| aigd::synth::video::Pan {
        heading_deg: (0..=(duration_s / frame_s).ceil() as usize)
            .map(|n| s.camera_heading(p, a.video_offset + n as f64 * frame_s))
            .collect(),
        px_per_deg: a.video_size.0 as f64 / a.video_fov,
    });
    let v = aigd::synth::video::TestVideo {
        width: a.video_size.0,
        height: a.video_size.1,
        rate: a.video_fps,
        duration_s,
        drop_every: a.video_drop_every,
        pan,
        ..Default::default()
    };
    std::fs::create_dir_all(&a.out_dir)?;
    let tmp = a
        .out_dir
        .join(format!(".{id}.clip.tmp-{}.mp4", std::process::id()));
    let r = aigd::synth::video::write_test_video(&tmp, &v)
        .map_err(anyhow::Error::from)
        .and_then(|_| Ok(std::fs::read(&tmp)?));
    let _ = std::fs::remove_file(&tmp);
    r
}
