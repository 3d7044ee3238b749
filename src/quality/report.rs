//! `aigd qa --html DIR`: one offline page with a row per session (verdict, reasons, figures)
//! and a small PNG per session: outdoors the heading against the GPS course, indoors the
//! heading with its turn labels. Pure: the command reads the work dirs and writes the files.

use super::course::{self, CourseParams};
use super::{QaReport, Verdict};
use crate::angle::wrap180;
use crate::labels::Turn;
use crate::session::gps::Fix;
use image::{Rgb, RgbImage};

/// Plot size, pixels.
pub const PLOT_W: u32 = 480;
pub const PLOT_H: u32 = 160;

/// What a plot needs from labels.parquet, per frame in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    pub t: Vec<f64>,
    pub heading_deg: Vec<f64>,
    pub turn: Vec<Turn>,
    /// The frame's GPS position (lat, lon), when it has one.
    pub position: Vec<Option<(f64, f64)>>,
}

const BG: Rgb<u8> = Rgb([255, 255, 255]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);
const HEADING: Rgb<u8> = Rgb([30, 30, 30]);
const COURSE: Rgb<u8> = Rgb([220, 40, 40]);
const LEFT: Rgb<u8> = Rgb([200, 220, 255]);
const RIGHT: Rgb<u8> = Rgb([255, 220, 180]);

/// The GPS course windows of a series: its frame positions as fixes.
pub fn course_windows(s: &Series) -> Vec<course::CourseWindow> {
    let fixes: Vec<Fix> =
        s.t.iter()
            .zip(&s.position)
            .filter_map(|(t, p)| {
                p.map(|(lat, lon)| Fix {
                    t: *t,
                    lat,
                    lon,
                    accuracy_m: 0.0,
                })
            })
            .collect();
    let frames: Vec<(f64, f64)> =
        s.t.iter()
            .copied()
            .zip(s.heading_deg.iter().copied())
            .collect();
    course::windows(&frames, &fixes, &CourseParams::default())
}

/// The plot of one session as PNG bytes. The heading is drawn in (−180, 180], shifted by the
/// course fit's offset (and drift) when there is one, so that it lies on the course dots.
pub fn plot_png(r: &QaReport, s: &Series) -> Vec<u8> {
    let mut img = RgbImage::from_pixel(PLOT_W, PLOT_H, BG);
    let (t0, t1) = match (s.t.first(), s.t.last()) {
        (Some(a), Some(b)) if b > a => (*a, *b),
        _ => return encode(&img),
    };
    let x = |t: f64| ((t - t0) / (t1 - t0) * (PLOT_W - 1) as f64).round() as i64;
    let y = |deg: f64| ((180.0 - wrap180(deg)) / 360.0 * (PLOT_H - 1) as f64).round() as i64;
    // Turn frames as bands (indoors and out), then grid lines at −90, 0 and 90.
    for (k, turn) in s.turn.iter().enumerate() {
        let c = match turn {
            Turn::Left => LEFT,
            Turn::Right => RIGHT,
            Turn::Front => continue,
        };
        let x0 = x(s.t[k]);
        let x1 = s.t.get(k + 1).map_or(x0, |t| x(*t).max(x0));
        for px in x0..=x1 {
            for py in 0..PLOT_H as i64 {
                put(&mut img, px, py, c);
            }
        }
    }
    for g in [-90.0, 0.0, 90.0] {
        for px in 0..PLOT_W as i64 {
            put(&mut img, px, y(g), GRID);
        }
    }
    let (offset, drift, tm) = match &r.gps_course {
        Some(c) => (
            c.offset_deg,
            c.drift_deg_per_s.unwrap_or(0.0),
            0.5 * (t0 + t1),
        ),
        None => (0.0, 0.0, 0.0),
    };
    let shift = |t: f64, h: f64| h - offset - drift * (t - tm);
    // The heading as a line, broken where it wraps or where frames are missing.
    for k in 1..s.t.len() {
        let (a, b) = (
            shift(s.t[k - 1], s.heading_deg[k - 1]),
            shift(s.t[k], s.heading_deg[k]),
        );
        let wraps = (wrap180(a) - wrap180(b)).abs() > 180.0;
        if s.t[k] - s.t[k - 1] > 1.01 || wraps {
            continue;
        }
        line(&mut img, (x(s.t[k - 1]), y(a)), (x(s.t[k]), y(b)), HEADING);
    }
    if r.gps_course.is_some() {
        for w in course_windows(s) {
            let (cx, cy) = (x(w.t), y(w.course_deg));
            for dx in -2..=2 {
                for dy in -2..=2 {
                    put(&mut img, cx + dx, cy + dy, COURSE);
                }
            }
        }
    }
    encode(&img)
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if (0..img.width() as i64).contains(&x) && (0..img.height() as i64).contains(&y) {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A straight line, by stepping the longer axis.
fn line(img: &mut RgbImage, a: (i64, i64), b: (i64, i64), c: Rgb<u8>) {
    let n = (b.0 - a.0).abs().max((b.1 - a.1).abs()).max(1);
    for i in 0..=n {
        let f = i as f64 / n as f64;
        let px = a.0 as f64 + f * (b.0 - a.0) as f64;
        let py = a.1 as f64 + f * (b.1 - a.1) as f64;
        put(img, px.round() as i64, py.round() as i64, c);
    }
}

fn encode(img: &RgbImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .expect("a PNG encodes into memory");
    out.into_inner()
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The files of the report directory of `sessions`: one `<session_id>.png` plot per session,
/// in the order given, then `index.html`.
pub fn files(sessions: &[(QaReport, Series)]) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::with_capacity(sessions.len() + 1);
    let mut rows = Vec::with_capacity(sessions.len());
    for (r, s) in sessions {
        let png = format!("{}.png", r.session_id);
        out.push((png.clone(), plot_png(r, s)));
        rows.push((r.clone(), png));
    }
    out.push(("index.html".to_string(), page(&rows).into_bytes()));
    out
}

/// The page: one row per session, `(report, png file name)`, in the order given.
pub fn page(rows: &[(QaReport, String)]) -> String {
    let count = |v: Verdict| rows.iter().filter(|(r, _)| r.verdict == v).count();
    let mut h = String::from(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' file:; style-src 'unsafe-inline'\">\n\
         <title>aigd qa</title>\n<style>\n\
         body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}\n\
         td,th{border-bottom:1px solid #ccc;padding:.4em .6em;vertical-align:top;text-align:left}\n\
         .good{color:#176e2a}.review{color:#9a6400}.reject{color:#b00020}\n\
         .verdict{font-weight:bold}.sid{white-space:nowrap}.fig{min-width:17em}.reasons{min-width:24em;max-width:40em}ul{margin:0;padding-left:1.1em}figcaption{font-size:80%;color:#555}\n\
         </style></head><body>\n",
    );
    h += &format!(
        "<h1>Curation report</h1>\n<p id=\"summary\">{} sessions: {} good, {} review, {} reject. \
         Verdicts, reasons and thresholds: docs/quality.md.</p>\n",
        rows.len(),
        count(Verdict::Good),
        count(Verdict::Review),
        count(Verdict::Reject)
    );
    h += "<table>\n<thead><tr><th>session</th><th>verdict</th><th>reasons</th><th>figures</th><th>plot</th></tr></thead>\n<tbody>\n";
    for (r, png) in rows {
        let reasons = if r.reasons.is_empty() {
            "none".to_string()
        } else {
            let items: String = r
                .reasons
                .iter()
                .map(|x| format!("<li>{}</li>", esc(x)))
                .collect();
            format!("<ul>{items}</ul>")
        };
        let rmse = r
            .gps_course_rmse_deg
            .map_or("none (no GPS course)".into(), |v| format!("{v:.1}°"));
        let swing = r
            .placement
            .swing_deg
            .map_or("unmeasured".into(), |v| format!("{v:.1}°"));
        let agreement = if r.heading_agreement.is_empty() {
            "no second absolute heading".to_string()
        } else {
            r.heading_agreement
                .iter()
                .map(|a| format!("{} vs {} {:.0}° RMS", a.a, a.b, a.rmse_deg))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let bias = r.gyro_bias.map_or("unmeasured".into(), |b| {
            format!("{:.2}°/s ({})", b.deg_per_s, b.method)
        });
        let sync = match &r.video_sync {
            None => "no video".to_string(),
            Some(e) => match e.offset_s {
                Some(x) => format!("{x:+.3} s ({} turns)", e.turns_used),
                None => format!("unmeasured ({})", esc(e.reason.as_deref().unwrap_or("-"))),
            },
        };
        let caption = if r.gps_course.is_some() {
            "heading (black, offset removed) against the GPS course (red); −180° to 180°"
        } else {
            "heading, −180° to 180°; LEFT frames blue, RIGHT orange"
        };
        h += &format!(
            "<tr class=\"session\" data-session=\"{id}\" data-verdict=\"{v}\"><td class=\"sid\">{id}</td>\
             <td class=\"verdict {v}\">{v}</td><td class=\"reasons\">{reasons}</td>\
             <td class=\"fig\">placement {pl} (swing {swing})<br>magnetometer {mag}<br>heading {hs}<br>\
             GPS course RMS {rmse}<br>{agree}<br>gyro bias {bias}<br>video offset {sync}<br>\
             {tr:.1} turn runs/min, {ts:.0}% turn frames<br>{walk}</td>\
             <td><figure><img src=\"{png}\" width=\"{w}\" height=\"{hh}\" alt=\"plot of {id}\">\
             <figcaption>{caption}</figcaption></figure></td></tr>\n",
            id = esc(&r.session_id),
            v = r.verdict,
            pl = r.placement.placement,
            mag = r.magnetometer.status,
            hs = r.heading_source,
            agree = agreement,
            bias = bias,
            sync = sync,
            tr = r.turn_runs_per_min,
            ts = 100.0 * r.labels.turn_frame_share,
            walk = match r.walk {
                None => "every frame kept (--trim none)".to_string(),
                Some(w) if !w.found => "no walk found: every frame kept".to_string(),
                Some(w) => format!(
                    "handling trimmed: {:.1} s before the walk, {:.1} s after",
                    w.trimmed_start_s, w.trimmed_end_s
                ),
            },
            png = esc(png),
            w = PLOT_W,
            hh = PLOT_H,
        );
    }
    h += "</tbody></table>\n</body></html>\n";
    h
}
