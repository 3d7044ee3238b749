//! `aigd stats`: class distribution per split and environment (the paper's label-imbalance
//! figure), turn events and hours of walking, read from the examples themselves.

use super::manifest::Manifest;
use super::*;
use crate::error::{Error, Location, Problem, Result};
use crate::labels::turns::turn_runs;
use polars::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Row {
    pub split: String,
    pub environment: String,
    pub sessions: u64,
    pub examples: u64,
    pub classes: ClassCounts,
    pub relabeled: u64,
    /// Turn events: runs of one direction, merged across one FRONT example, ended by a missing
    /// frame (the rule of `aigd turns`).
    pub turn_events: u64,
    /// Examples × frame interval.
    pub hours: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    pub rows: Vec<Row>,
    pub total: Row,
    /// Sessions per curation verdict: those in the dataset (`good`, `review`, `reject`, or
    /// `unknown` without qa.json) and those the split left out (`excluded`).
    pub verdicts: std::collections::BTreeMap<String, u64>,
}

/// An example's frame index and turn labels (left, right), `None` when neither.
pub type TurnFrame = (u32, Option<(bool, bool)>);

/// Turn events in one session's examples, given in frame order as (frame_index, turn labels
/// (left, right); `None` when neither): the runs of `aigd turns` ([`turn_runs`]), a relabelled
/// LEFT|RIGHT frame being a direction of its own.
pub fn count_turn_events(frames: &[TurnFrame]) -> u64 {
    turn_runs(frames).len() as u64
}

pub fn stats(root: &Path) -> Result<Stats> {
    let mp = root.join(MANIFEST_FILE);
    let text = std::fs::read(&mp).map_err(|e| Error::io(&mp, e))?;
    let m: Manifest = serde_json::from_slice(&text).map_err(|e| {
        Error::input(
            Location::at(&mp, e.line() as u64, e.column() as u64),
            Problem::unreadable("a dataset manifest", e),
            "run aigd validate on it",
        )
    })?;
    let dt = 1.0 / m.params.fps;
    let mut rows = Vec::new();
    let mut total = Row {
        split: "all".into(),
        environment: "all".into(),
        ..Row::default()
    };
    for split in Split::ALL {
        let ep = root.join(split.name()).join(EXAMPLES_FILE);
        let bad = |e: PolarsError| {
            Error::input(
                Location::file(&ep),
                Problem::unreadable("an examples table", e),
                "run aigd validate on the dataset",
            )
        };
        let f = std::fs::File::open(&ep).map_err(|e| Error::io(&ep, e))?;
        let df = ParquetReader::new(f)
            .with_columns(Some(
                [
                    "session_id",
                    "environment",
                    "frame_index",
                    "left",
                    "right",
                    "front",
                    "label_source",
                ]
                .map(String::from)
                .to_vec(),
            ))
            .finish()
            .map_err(bad)?;
        let s = |n: &str| df.column(n).and_then(|c| c.str().cloned()).map_err(bad);
        let b = |n: &str| df.column(n).and_then(|c| c.bool().cloned()).map_err(bad);
        let (sid, env, src) = (s("session_id")?, s("environment")?, s("label_source")?);
        let (l, r, fr) = (b("left")?, b("right")?, b("front")?);
        let fi = df
            .column("frame_index")
            .and_then(|c| c.u32().cloned())
            .map_err(bad)?;
        let mut by_env: BTreeMap<String, Row> = BTreeMap::new();
        let mut per_session: BTreeMap<(String, String), Vec<TurnFrame>> = BTreeMap::new();
        for i in 0..df.height() {
            let en = env.get(i).unwrap_or("?").to_string();
            let row = by_env.entry(en.clone()).or_insert_with(|| Row {
                split: split.name().into(),
                environment: en.clone(),
                ..Row::default()
            });
            let (li, ri, fi_) = (
                l.get(i) == Some(true),
                r.get(i) == Some(true),
                fr.get(i) == Some(true),
            );
            row.examples += 1;
            row.classes.add(li, ri, fi_);
            row.relabeled += (src.get(i) == Some("relabel")) as u64;
            per_session
                .entry((en, sid.get(i).unwrap_or("").to_string()))
                .or_default()
                .push((fi.get(i).unwrap_or(0), (li || ri).then_some((li, ri))));
        }
        for ((en, _), mut frames) in per_session {
            frames.sort();
            let row = by_env.get_mut(&en).expect("environment seen");
            row.sessions += 1;
            row.turn_events += count_turn_events(&frames);
        }
        for mut row in by_env.into_values() {
            row.hours = row.examples as f64 * dt / 3600.0;
            total.sessions += row.sessions;
            total.examples += row.examples;
            total.classes.merge(&row.classes);
            total.relabeled += row.relabeled;
            total.turn_events += row.turn_events;
            total.hours += row.hours;
            rows.push(row);
        }
    }
    let mut verdicts = std::collections::BTreeMap::new();
    for s in &m.sessions {
        let v = s.verdict.map_or("unknown".to_string(), |v| v.to_string());
        *verdicts.entry(v).or_insert(0) += 1;
    }
    verdicts.insert("excluded".to_string(), m.excluded.len() as u64);
    Ok(Stats {
        rows,
        total,
        verdicts,
    })
}

/// The distribution as a table for people.
pub fn table(s: &Stats) -> String {
    use std::fmt::Write as _;
    let mut out = String::from(
        "split  environment  sessions  examples    LEFT        RIGHT       FRONT          multi   relabelled  turn events  hours\n",
    );
    let pct = |n: u64, d: u64| {
        if d == 0 {
            0.0
        } else {
            n as f64 * 100.0 / d as f64
        }
    };
    for r in s.rows.iter().chain(std::iter::once(&s.total)) {
        let c = &r.classes;
        let _ = writeln!(
            out,
            "{:<6} {:<12} {:>8} {:>9} {:>6} {:>4.1}% {:>6} {:>4.1}% {:>7} {:>5.1}% {:>6} {:>10} {:>12} {:>6.2}",
            r.split,
            r.environment,
            r.sessions,
            r.examples,
            c.left,
            pct(c.left, r.examples),
            c.right,
            pct(c.right, r.examples),
            c.front,
            pct(c.front, r.examples),
            c.multi,
            r.relabeled,
            r.turn_events,
            r.hours
        );
    }
    let v: Vec<String> = s.verdicts.iter().map(|(k, n)| format!("{k} {n}")).collect();
    let _ = writeln!(out, "sessions by curation verdict: {}", v.join(", "));
    out
}

/// A bar chart PNG: per split and environment, the share of examples labelled LEFT, RIGHT,
/// FRONT and multi-label, with the percentages written over the bars.
pub fn plot(s: &Stats) -> image::GrayImage {
    use crate::review::font::draw_text;
    let bars = 4u32;
    let (bw, gap, left, top, plot_h) = (22u32, 26u32, 60u32, 50u32, 300u32);
    let groups = s.rows.len().max(1) as u32;
    let w = left + groups * (bars * bw + gap) + 20;
    let h = top + plot_h + 60;
    let mut img = image::GrayImage::from_pixel(w, h, image::Luma([255]));
    let shades = [40u8, 100, 160, 210];
    // Axis and 0/50/100 % ticks.
    for y in top..=top + plot_h {
        img.put_pixel(left - 4, y, image::Luma([0]));
    }
    for (pct, label) in [(0u32, "0"), (50, "50"), (100, "100%")] {
        let y = top + plot_h - plot_h * pct / 100;
        for x in left - 8..w - 10 {
            if pct == 0 || x % 4 == 0 {
                img.put_pixel(x, y, image::Luma([if pct == 0 { 0 } else { 190 }]));
            }
        }
        draw_text(&mut img, 4, y.saturating_sub(4), label, 0, 1);
    }
    // Legend.
    for (i, name) in ["LEFT", "RIGHT", "FRONT", "MULTI"].iter().enumerate() {
        let x = left + i as u32 * 110;
        for dy in 0..12 {
            for dx in 0..12 {
                img.put_pixel(x + dx, 12 + dy, image::Luma([shades[i]]));
            }
        }
        draw_text(&mut img, x + 18, 14, name, 0, 1);
    }
    for (g, r) in s.rows.iter().enumerate() {
        let x0 = left + g as u32 * (bars * bw + gap);
        let c = &r.classes;
        let n = r.examples.max(1) as f64;
        for (i, v) in [c.left, c.right, c.front, c.multi].iter().enumerate() {
            let frac = *v as f64 / n;
            let bh = (frac * plot_h as f64).round() as u32;
            let x = x0 + i as u32 * bw;
            for y in top + plot_h - bh..top + plot_h {
                for dx in 1..bw - 1 {
                    img.put_pixel(x + dx, y, image::Luma([shades[i]]));
                }
            }
            let label = format!("{:.0}", frac * 100.0);
            draw_text(
                &mut img,
                x + 2,
                (top + plot_h - bh).saturating_sub(10),
                &label,
                0,
                1,
            );
        }
        draw_text(
            &mut img,
            x0,
            top + plot_h + 10,
            &r.split.to_uppercase(),
            0,
            2,
        );
        draw_text(
            &mut img,
            x0,
            top + plot_h + 30,
            &r.environment.to_uppercase(),
            0,
            1,
        );
        draw_text(
            &mut img,
            x0,
            top + plot_h + 42,
            &r.examples.to_string(),
            0,
            1,
        );
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turn_events_are_counted_as_aigd_turns_counts_them() {
        let (l, r) = (Some((true, false)), Some((false, true)));
        let t = |v: &[TurnFrame]| count_turn_events(v);
        assert_eq!(t(&[(0, None), (1, l), (2, l), (3, None)]), 1);
        // One FRONT frame between runs of one direction: one event.
        assert_eq!(t(&[(1, l), (2, None), (3, l)]), 1);
        assert_eq!(t(&[(1, l), (2, None), (3, None), (4, l)]), 2);
        // Another direction, or a dropped frame, ends a run.
        assert_eq!(t(&[(1, l), (2, r)]), 2);
        assert_eq!(t(&[(1, l), (2, None), (3, r)]), 2);
        assert_eq!(t(&[(1, l), (3, l)]), 2);
        assert_eq!(t(&[]), 0);
    }
}
