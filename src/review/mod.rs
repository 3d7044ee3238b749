//! Review sheets for annotators (docs/relabel.md): one PNG per turn event, with the frames from
//! 2 s before its onset to its end, each captioned with its time and automatic label, and the
//! heading plotted underneath; and an offline index.html that lists them with a copy-ready
//! relabel row each.

pub mod font;

use crate::angle::unwrap;
use crate::labels::turns::{LabelledFrame, TurnEvent};
use crate::labels::Turn;
use font::draw_text;
use image::{GrayImage, Luma};
use std::collections::HashMap;

const TILE: u32 = 128;
const CAPTION: u32 = 14;
const PLOT: u32 = 96;
const COLS: usize = 8;

/// Seconds of frames shown before a turn's onset.
pub const LEAD_S: f64 = 2.0;

fn line(img: &mut GrayImage, (x0, y0): (i64, i64), (x1, y1): (i64, i64), v: u8) {
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let (mut x, mut y, mut err) = (x0, y0, dx + dy);
    loop {
        if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Luma([v]));
        }
        if x == x1 && y == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// Draws one sheet. `frames` are the session's labelled frames in order; `pictures` its decoded
/// 128×128 frames by index (missing ones are drawn grey).
pub fn sheet(
    event: &TurnEvent,
    frames: &[LabelledFrame],
    pictures: &HashMap<u32, GrayImage>,
    fps: f64,
) -> GrayImage {
    let lead = (LEAD_S * fps).round() as u32;
    let shown: Vec<&LabelledFrame> = frames
        .iter()
        .filter(|f| f.frame_index + lead >= event.first_frame && f.frame_index <= event.last_frame)
        .collect();
    let cols = shown.len().clamp(1, COLS) as u32;
    let rows = shown.len().div_ceil(COLS).max(1) as u32;
    let (w, h) = (cols * TILE, rows * (TILE + CAPTION) + PLOT);
    let mut img = GrayImage::from_pixel(w, h, Luma([24]));
    for (i, f) in shown.iter().enumerate() {
        let (x, y) = (
            (i as u32 % cols) * TILE,
            (i as u32 / cols) * (TILE + CAPTION),
        );
        match pictures.get(&f.frame_index) {
            Some(p) => image::imageops::overlay(&mut img, p, x as i64, y as i64),
            None => {
                for yy in y..y + TILE {
                    for xx in x..x + TILE {
                        img.put_pixel(xx, yy, Luma([70]));
                    }
                }
            }
        }
        let label = match f.turn {
            Turn::Left => "L",
            Turn::Right => "R",
            Turn::Front => "F",
        };
        let text = format!("{:+.1}s {label}", f.t - event.t_start);
        // Frames of the event itself are captioned bright, the lead-in dim.
        let v = if f.frame_index >= event.first_frame {
            255
        } else {
            150
        };
        draw_text(&mut img, x + 4, y + TILE + 3, &text, v, 1);
    }
    // Heading under the frames, autoscaled, with the onset marked.
    let top = rows * (TILE + CAPTION);
    let psi = unwrap(&shown.iter().map(|f| f.heading_deg).collect::<Vec<_>>());
    if psi.len() >= 2 {
        let (lo, hi) = psi
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let span = (hi - lo).max(20.0);
        let mid = (hi + lo) / 2.0;
        let px = |i: usize| (i as f64 / (psi.len() - 1) as f64 * (w - 1) as f64) as i64;
        let py = |v: f64| {
            (top as f64 + 6.0 + (1.0 - ((v - mid) / span + 0.5)) * (PLOT as f64 - 12.0)) as i64
        };
        if let Some(onset) = shown
            .iter()
            .position(|f| f.frame_index >= event.first_frame)
        {
            line(
                &mut img,
                (px(onset), top as i64),
                (px(onset), (top + PLOT - 1) as i64),
                110,
            );
        }
        // Two pixels thick, so that the line survives a browser scaling the sheet down.
        for i in 1..psi.len() {
            for dy in 0..2 {
                line(
                    &mut img,
                    (px(i - 1), py(psi[i - 1]) + dy),
                    (px(i), py(psi[i]) + dy),
                    255,
                );
            }
        }
        draw_text(&mut img, 4, top + 4, &format!("{:.0}", span), 150, 1);
    }
    img
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The review page: every turn, its sheet and a relabel row to copy into the relabel file.
pub fn index_html(events: &[TurnEvent]) -> String {
    let mut s = String::from(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>aigd turn review</title>\n\
<style>body{font-family:sans-serif;margin:1em;background:#fafafa}section{margin:1.5em 0;padding:.5em;background:#fff;border:1px solid #ccc}\
img{max-width:100%;image-rendering:pixelated}code{background:#eee;padding:.2em .4em;user-select:all}</style></head><body>\n\
<h1>Turn review</h1>\n<p>Each sheet shows the frames from 2 s before a turn to its end (time from onset, automatic label) and the heading below. \
Copy a row into the relabel file and edit <code>labels</code> to every walkable direction, e.g. <code>LEFT|RIGHT</code>. Header:</p>\n\
<p><code>session_id,turn_id,t_start,t_end,labels,annotator,note</code></p>\n",
    );
    for e in events {
        let id = esc(&e.turn_id);
        s.push_str(&format!(
            "<section id=\"{id}\"><h2>{id}</h2><p>{} {:.0}°, {:.1} s, frames {}–{}</p>\n<img src=\"{id}.png\" alt=\"frames and heading of {id}\">\n<p>Relabel row: <code>{},{id},,,{},,</code></p></section>\n",
            e.direction,
            e.angle_deg,
            e.t_end - e.t_start,
            e.first_frame,
            e.last_frame,
            esc(&e.session_id),
            e.direction
        ));
    }
    if events.is_empty() {
        s.push_str("<p>No turn events.</p>\n");
    }
    s.push_str("</body></html>\n");
    s
}
