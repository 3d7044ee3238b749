use crate::cli::TurnsArgs;
use aigd::labels::turns::{turn_events, TurnEvent};
use aigd::work::labels::read_labels;
use aigd::write::atomic::write_atomic;
use std::fmt::Write as _;
use std::io::Write as _;

fn csv(events: &[TurnEvent]) -> String {
    let mut s = String::from(
        "session_id,turn_id,t_start,t_end,direction,angle_deg,first_frame,last_frame\n",
    );
    for e in events {
        let _ = writeln!(
            s,
            "{},{},{:.3},{:.3},{},{:.1},{},{}",
            e.session_id,
            e.turn_id,
            e.t_start,
            e.t_end,
            e.direction,
            e.angle_deg,
            e.first_frame,
            e.last_frame
        );
    }
    s
}

pub fn run(a: &TurnsArgs) -> anyhow::Result<()> {
    let mut events = Vec::new();
    for f in aigd::work::label_files(&a.work_dirs)? {
        let (id, frames, meta) = read_labels(&f)?;
        let rec = aigd::work::LabelRecord::from_metadata(&f, &meta)?;
        let (fps, w) = (rec.fps, rec.window_s);
        events.extend(turn_events(&id, &frames, fps, w));
    }
    if let Some(out) = &a.out {
        let text = csv(&events);
        write_atomic(out, a.force, |w| {
            w.write_all(text.as_bytes())
                .map_err(|e| aigd::Error::io(out, e))
        })?;
    }
    if a.json {
        super::emit(&serde_json::to_string(&events)?)
    } else if a.out.is_none() {
        super::emit(csv(&events).trim_end())
    } else {
        super::emit(&format!(
            "{} turn events -> {}",
            events.len(),
            a.out.as_ref().unwrap().display()
        ))
    }
}
