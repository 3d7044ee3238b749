//! Turn events: the annotators' worklist (docs/relabel.md). A turn event is a contiguous run of
//! LEFT or RIGHT frames; runs of the same direction split by at most one FRONT frame are merged.

use super::Turn;
use serde::Serialize;

/// One labelled frame as the worklist needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledFrame {
    pub frame_index: u32,
    pub t: f64,
    pub heading_deg: f64,
    pub delta_deg: f64,
    pub turn: Turn,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TurnEvent {
    pub session_id: String,
    /// `<session_id>-f<first_frame>`: stable across reruns that give the same labels.
    pub turn_id: String,
    /// Time of the first frame, Unix s.
    pub t_start: f64,
    /// One frame interval after the last frame: the event covers [t_start, t_end).
    pub t_end: f64,
    pub direction: Turn,
    /// Heading change over the event: Δ summed over its frames, scaled by the frame interval
    /// over W (the windows of consecutive frames tile the heading when 1/fps = W).
    pub angle_deg: f64,
    pub first_frame: u32,
    pub last_frame: u32,
}

/// The turn runs of one session's frames, given in frame order as (frame index, direction;
/// `None` for FRONT): index ranges (first, last) into `frames` with their direction. A run is
/// contiguous frames of one direction; two runs of the same direction split by exactly one
/// FRONT frame are one. A missing frame index (a frame dropped for coverage) ends a run. The
/// one rule of `aigd turns` and `aigd stats`.
pub fn turn_runs<D: PartialEq + Copy>(frames: &[(u32, Option<D>)]) -> Vec<(D, usize, usize)> {
    let mut runs: Vec<(D, usize, usize)> = Vec::new();
    for (i, &(k, dir)) in frames.iter().enumerate() {
        let Some(dir) = dir else {
            continue;
        };
        match runs.last_mut() {
            Some((d, _, end)) if *d == dir && *end + 1 == i && frames[*end].0 + 1 == k => *end = i,
            Some((d, _, end))
                if *d == dir
                    && *end + 2 == i
                    && frames[*end + 1].1.is_none()
                    && frames[*end].0 + 2 == k =>
            {
                *end = i
            }
            _ => runs.push((dir, i, i)),
        }
    }
    runs
}

/// Turn events of one session, from its frames in frame order (runs by [`turn_runs`]).
pub fn turn_events(
    session_id: &str,
    frames: &[LabelledFrame],
    fps: f64,
    window_s: f64,
) -> Vec<TurnEvent> {
    let keyed: Vec<(u32, Option<Turn>)> = frames
        .iter()
        .map(|f| (f.frame_index, (f.turn != Turn::Front).then_some(f.turn)))
        .collect();
    let runs = turn_runs(&keyed);
    let scale = 1.0 / (fps * window_s);
    runs.into_iter()
        .map(|(d, a, b)| TurnEvent {
            session_id: session_id.to_string(),
            turn_id: format!("{session_id}-f{}", frames[a].frame_index),
            t_start: frames[a].t,
            t_end: frames[b].t + 1.0 / fps,
            direction: d,
            angle_deg: frames[a..=b].iter().map(|f| f.delta_deg).sum::<f64>() * scale,
            first_frame: frames[a].frame_index,
            last_frame: frames[b].frame_index,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(s: &str) -> Vec<LabelledFrame> {
        s.chars()
            .enumerate()
            .filter(|(_, c)| *c != ' ')
            .map(|(i, c)| {
                let (turn, d) = match c {
                    'L' => (Turn::Left, -10.0),
                    'R' => (Turn::Right, 10.0),
                    _ => (Turn::Front, 1.0),
                };
                LabelledFrame {
                    frame_index: i as u32,
                    t: 100.0 + i as f64 / 2.0,
                    heading_deg: 0.0,
                    delta_deg: d,
                    turn,
                }
            })
            .collect()
    }

    #[test]
    fn runs_merge_across_one_front_frame_only() {
        let ev = turn_events("s", &frames("FLLFLLFFLLRRFR"), 2.0, 0.5);
        let got: Vec<(Turn, u32, u32)> = ev
            .iter()
            .map(|e| (e.direction, e.first_frame, e.last_frame))
            .collect();
        assert_eq!(
            got,
            vec![
                (Turn::Left, 1, 5),
                (Turn::Left, 8, 9),
                (Turn::Right, 10, 13)
            ]
        );
        assert_eq!(ev[0].turn_id, "s-f1");
        assert_eq!(ev[0].t_start, 100.5);
        assert_eq!(ev[0].t_end, 103.0);
        // Four LEFT frames of -10° and one FRONT frame of +1°.
        assert_eq!(ev[0].angle_deg, -39.0);
    }

    #[test]
    fn a_dropped_frame_ends_a_run() {
        // Frame 3 is missing (the space): LL then LL, not one run.
        let ev = turn_events("s", &frames("FLL LL"), 2.0, 0.5);
        assert_eq!(ev.len(), 2);
    }
}
