use crate::cli::{MountArg, SynthArgs};
use aigd::session::{SessionMeta, VideoRef, FORMAT};
use aigd::synth::{generate, Mount, SynthParams};
use aigd::write::session::{sensors_csv, write_session_dir, SessionFile};
use serde_json::json;

pub fn run(a: &SynthArgs) -> anyhow::Result<()> {
    let mut written = Vec::new();
    for k in 0..a.count {
        let p = SynthParams {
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
            ..SynthParams::default()
        };
        let id = format!("synth-{}", p.seed);
        let s = generate(&p);
        let meta = SessionMeta {
            format: FORMAT.to_string(),
            session_id: id.clone(),
            scene: a.scene.clone(),
            environment: a.environment,
            forward_axis: None,
            route_index: None,
            video: a.video.then(|| VideoRef {
                path: "clip.mp4".into(),
                start_time: p.start_time + a.video_offset,
                sync: None,
            }),
            import: None,
            start_time_known: None,
            notes: Some(format!(
                "{} synth: seed {}, {} Hz, {} s, {:?} mount tilted {}°, sway {}° at {} steps/s, noise x{}, hard iron {}, disturbances {}; truth.csv holds the expected labels",
                aigd::TOOL, p.seed, p.rate_hz, p.duration_s, p.mount, p.tilt_deg, p.sway_deg, p.step_hz, p.noise, p.hard_iron, p.disturbances
            )),
        };
        let sensors = sensors_csv(
            s.rows.iter().map(|r| {
                (
                    r.t,
                    r.acc.into(),
                    r.gyr.into(),
                    Some(r.mag.into()),
                    Some(r.steps),
                )
            }),
            true,
            true,
        );
        let street = p
            .outdoor
            .then(|| aigd::synth::outdoor::street(&p, &s.turns));
        let mut truth = String::from("frame_index,t,heading_deg,delta_deg,label");
        if street.is_some() {
            truth.push_str(",step_index,maneuver,dist_to_boundary_m");
        }
        truth.push('\n');
        for f in &s.truth {
            truth.push_str(&format!(
                "{},{:.6},{:.4},{:.4},{}",
                f.frame_index, f.t, f.heading_deg, f.delta_deg, f.turn
            ));
            if let Some(st) = &street {
                let (k, m, d) = aigd::synth::outdoor::truth_at(st, f.t - p.start_time);
                truth.push_str(&format!(",{k},{m},{d:.2}"));
            }
            truth.push('\n');
        }
        let dir = a.out_dir.join(&id);
        let mut files = vec![
            SessionFile {
                name: "sensors.csv".into(),
                bytes: sensors.into_bytes(),
            },
            SessionFile {
                name: "truth.csv".into(),
                bytes: truth.into_bytes(),
            },
        ];
        if let Some(st) = &street {
            let mut gps = String::from("time,lat,lon,accuracy_m\n");
            for f in &st.gps {
                gps.push_str(&format!(
                    "{:.3},{:.7},{:.7},{:.2}\n",
                    f.t, f.lat, f.lon, f.accuracy_m
                ));
            }
            files.push(SessionFile {
                name: "gps.csv".into(),
                bytes: gps.into_bytes(),
            });
            files.push(SessionFile {
                name: "directions.json".into(),
                bytes: st.directions_json.clone().into_bytes(),
            });
        }
        if a.video {
            files.push(SessionFile {
                name: "clip.mp4".into(),
                bytes: test_video(a, &id, &s, &p)?,
            });
        }
        write_session_dir(&dir, a.force, &meta, &files)?;
        written.push(json!({
            "session_id": id,
            "dir": dir,
            "rows": s.rows.len(),
            "turns": s.turns.len(),
            "frames": s.truth.len(),
        }));
    }
    if a.json {
        super::emit(&json!({ "sessions": written }).to_string())
    } else {
        for w in &written {
            super::emit(&format!(
                "{}: {} rows, {} turns, {} expected frames -> {}",
                w["session_id"].as_str().unwrap_or_default(),
                w["rows"],
                w["turns"],
                w["frames"],
                w["dir"].as_str().unwrap_or_default()
            ))?;
        }
        Ok(())
    }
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
