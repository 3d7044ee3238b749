//! Label figures for curation (issue 12, "Labels"): how often a session turns, and how much of
//! it is one-frame flicker, which a phone that swings or a noisy heading produces. For
//! comparison, the paper's corpus is 20% turn frames.

use crate::labels::{turn_runs, Frame, Turn};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct LabelFigures {
    pub frames: usize,
    /// Turn runs (maximal runs of LEFT or of RIGHT frames) per minute of labelled frames.
    pub turn_runs_per_min: f64,
    /// Share of frames labelled LEFT or RIGHT.
    pub turn_frame_share: f64,
    /// Share of turn runs one frame long.
    pub one_frame_run_share: f64,
}

/// The figures of labelled frames at `fps`. Runs are counted over consecutive frame indices, so
/// a hole in the frames (a gap in the sensors) ends a run.
pub fn figures(frames: &[Frame], fps: f64) -> LabelFigures {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=frames.len() {
        let hole = i == frames.len() || frames[i].frame_index != frames[i - 1].frame_index + 1;
        if hole {
            let turns: Vec<Turn> = frames[start..i].iter().map(|f| f.turn).collect();
            runs.extend(turn_runs(&turns));
            start = i;
        }
    }
    let n = frames.len();
    let minutes = n as f64 / fps / 60.0;
    let turn = frames.iter().filter(|f| f.turn != Turn::Front).count();
    let single = runs.iter().filter(|(_, a, b)| a == b).count();
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    LabelFigures {
        frames: n,
        turn_runs_per_min: if minutes > 0.0 {
            runs.len() as f64 / minutes
        } else {
            0.0
        },
        turn_frame_share: ratio(turn, n),
        one_frame_run_share: ratio(single, runs.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(s: &str, hole_at: Option<usize>) -> Vec<Frame> {
        s.chars()
            .enumerate()
            .map(|(i, c)| Frame {
                frame_index: i as u32 + hole_at.filter(|h| i >= *h).map_or(0, |_| 5),
                t: i as f64 / 2.0,
                heading_deg: 0.0,
                delta_deg: 0.0,
                turn: match c {
                    'L' => Turn::Left,
                    'R' => Turn::Right,
                    _ => Turn::Front,
                },
                intent: Default::default(),
            })
            .collect()
    }

    #[test]
    fn runs_shares_and_rate() {
        // 120 frames = 1 min at 2 fps: runs LLL, R, LL (one of three is one frame long).
        let s = format!(
            "{}LLLFR{}LL{}",
            "F".repeat(10),
            "F".repeat(50),
            "F".repeat(53)
        );
        let f = figures(&frames(&s, None), 2.0);
        assert_eq!(f.frames, 120);
        assert!((f.turn_runs_per_min - 3.0).abs() < 1e-12, "{f:?}");
        assert!((f.turn_frame_share - 6.0 / 120.0).abs() < 1e-12);
        assert!((f.one_frame_run_share - 1.0 / 3.0).abs() < 1e-12);
        // A hole splits a run in two.
        let f = figures(&frames("FLLLLF", Some(3)), 2.0);
        assert!((f.one_frame_run_share - 0.0).abs() < 1e-12);
        assert!(
            (f.turn_runs_per_min - 2.0 / (6.0 / 120.0)).abs() < 1e-9,
            "{f:?}"
        );
    }
}
