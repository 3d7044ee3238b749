//! Horizontal image motion between successively decoded frames, for the video–sensor sync
//! estimate (`crate::sync`). A walker's turn pans the whole picture sideways; the pan is
//! measured cheaply during the decode pass that ingest makes anyway:
//!
//! - **a profile per frame**: the mean luma of each column of the horizon band (the middle 30%
//!   of the upright picture's height), over about [`PROFILE_WIDTH`] columns, read straight from
//!   the decoder's luma plane (every k-th pixel, no scaling). The band and the columns are taken
//!   in the upright picture, after the display matrix: a horizontal pan of a portrait phone is a
//!   vertical shift in its coded frames.
//! - **the shift between two successive profiles**: the lag, in profile columns, that maximises
//!   the normalised cross-correlation of their gradients (insensitive to exposure changes),
//!   refined to a fraction of a column by a parabola through the peak.
//!
//! Successive means successively decoded and next to each other in presentation order: where
//! `--decode needed` skips frames, the pass calls [`MotionMeter::gap`] and no sample spans the
//! skipped frames, so every sample is one a full decode also gives. Each sample keeps both times.

use super::picture::Orientation;
use ffmpeg_next as ff;
use serde::Serialize;

/// Columns of the profile (about; fewer for narrow pictures).
pub const PROFILE_WIDTH: usize = 160;
/// Largest shift searched, as a share of the profile width.
const MAX_SHIFT_SHARE: f64 = 0.25;
/// Pairs whose gradients correlate worse than this at their best shift give no sample (a cut,
/// a blank or a featureless picture).
const MIN_CORRELATION: f64 = 0.5;

/// The pan between two successively decoded frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionSample {
    /// Presentation times of the two frames, seconds from pts 0.
    pub t0: f64,
    pub t1: f64,
    /// How far the picture moved right between them, as a share of the picture's width
    /// (negative: it moved left, as it does when the camera turns right).
    pub shift: f64,
    /// The normalised correlation at that shift.
    pub correlation: f64,
}

/// Reads a profile per decoded frame and turns successive pairs into samples.
#[derive(Debug, Clone)]
pub struct MotionMeter {
    orientation: Orientation,
    prev: Option<(f64, Vec<f64>)>,
    pub samples: Vec<MotionSample>,
    /// Frames whose pixel format has no directly readable luma plane.
    pub unsupported_frames: u64,
}

impl MotionMeter {
    pub fn new(orientation: Orientation) -> MotionMeter {
        MotionMeter {
            orientation,
            prev: None,
            samples: Vec::new(),
            unsupported_frames: 0,
        }
    }

    /// The next frame pushed does not follow the last one in presentation order (the decoder
    /// skipped frames between them): no sample spans the gap.
    pub fn gap(&mut self) {
        self.prev = None;
    }

    /// A frame decoded at `t` seconds, after the one before it in decoding order.
    pub fn push(&mut self, t: f64, f: &ff::frame::Video) {
        let Some(bytes) = luma_bytes(f.format()) else {
            self.unsupported_frames += 1;
            self.prev = None;
            return;
        };
        let plane = Plane {
            data: f.data(0),
            stride: f.stride(0),
            width: f.width() as usize,
            height: f.height() as usize,
            bytes,
        };
        let p = profile(&plane, self.orientation);
        if let Some((t0, q)) = &self.prev {
            if let Some((shift, correlation)) = shift(q, &p) {
                self.samples.push(MotionSample {
                    t0: *t0,
                    t1: t,
                    shift: shift / p.len() as f64,
                    correlation,
                });
            }
        }
        self.prev = Some((t, p));
    }
}

/// Bytes per luma sample of formats whose plane 0 is luma, little-endian: 1 or 2.
fn luma_bytes(f: ff::format::Pixel) -> Option<usize> {
    use ff::format::Pixel as P;
    match f {
        P::YUV420P
        | P::YUVJ420P
        | P::YUV422P
        | P::YUVJ422P
        | P::YUV444P
        | P::YUVJ444P
        | P::NV12
        | P::NV21
        | P::GRAY8
        | P::YUV440P
        | P::YUVJ440P
        | P::YUV411P => Some(1),
        P::YUV420P10LE
        | P::YUV422P10LE
        | P::YUV444P10LE
        | P::YUV420P12LE
        | P::P010LE
        | P::GRAY10LE => Some(2),
        _ => None,
    }
}

/// A luma plane as the decoder holds it.
pub struct Plane<'a> {
    pub data: &'a [u8],
    pub stride: usize,
    pub width: usize,
    pub height: usize,
    /// 1 for 8-bit samples, 2 for 16-bit little-endian ones (only the high byte is read).
    pub bytes: usize,
}

impl Plane<'_> {
    fn at(&self, x: usize, y: usize) -> f64 {
        let i = y * self.stride + x * self.bytes + (self.bytes - 1);
        self.data[i] as f64
    }
}

/// The upright picture's horizon-band profile, left to right.
pub fn profile(p: &Plane, o: Orientation) -> Vec<f64> {
    // In the coded frame: does the upright horizontal run along x (0, 180) or y (90, 270)?
    let along_x = o.clockwise.is_multiple_of(180);
    let (len, across) = if along_x {
        (p.width, p.height)
    } else {
        (p.height, p.width)
    };
    let n = PROFILE_WIDTH.min(len).max(1);
    let band = (across as f64 * 0.35) as usize..((across as f64 * 0.65) as usize).max(1);
    let step_across = (band.len() / 24).max(1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let c = (i * len + len / 2) / n;
        let (mut sum, mut k) = (0.0, 0.0);
        for a in band.clone().step_by(step_across) {
            sum += if along_x { p.at(c, a) } else { p.at(a, c) };
            k += 1.0;
        }
        out.push(sum / k);
    }
    // Coded order to upright left-to-right: 180 and 90 run backwards, and a flip reverses.
    let backwards = (o.clockwise == 180 || o.clockwise == 90) != o.hflip;
    if backwards {
        out.reverse();
    }
    out
}

/// The shift s (profile columns, fractional) with b(x) ≈ a(x − s), and the normalised
/// correlation of the gradients there; None when no shift correlates well enough.
pub fn shift(a: &[f64], b: &[f64]) -> Option<(f64, f64)> {
    let ga: Vec<f64> = a.windows(2).map(|w| w[1] - w[0]).collect();
    let gb: Vec<f64> = b.windows(2).map(|w| w[1] - w[0]).collect();
    let n = ga.len().min(gb.len());
    let max = ((n as f64 * MAX_SHIFT_SHARE) as i64).max(1);
    let corr = |s: i64| -> f64 {
        // Overlap of a at x − s with b at x.
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for x in 0..n as i64 {
            let xa = x - s;
            if xa < 0 || xa >= n as i64 {
                continue;
            }
            let (u, v) = (ga[xa as usize], gb[x as usize]);
            sab += u * v;
            saa += u * u;
            sbb += v * v;
        }
        if saa <= 0.0 || sbb <= 0.0 {
            0.0
        } else {
            sab / (saa * sbb).sqrt()
        }
    };
    let cs: Vec<f64> = (-max..=max).map(corr).collect();
    let (best, &c) = cs.iter().enumerate().max_by(|x, y| x.1.total_cmp(y.1))?;
    if c < MIN_CORRELATION {
        return None;
    }
    let mut s = best as f64 - max as f64;
    if best > 0 && best + 1 < cs.len() {
        let (l, r) = (cs[best - 1], cs[best + 1]);
        let d = l - 2.0 * c + r;
        if d < 0.0 {
            s += 0.5 * (l - r) / d;
        }
    }
    Some((s, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(u: f64) -> f64 {
        128.0
            + 40.0 * (u / 17.3 * std::f64::consts::TAU).sin()
            + 30.0 * (u / 41.9 * std::f64::consts::TAU + 1.0).sin()
    }

    #[test]
    fn a_shifted_profile_is_found_to_a_fraction_of_a_column() {
        let a: Vec<f64> = (0..160).map(|x| scene(x as f64)).collect();
        for s in [-12.3, -3.0, 0.0, 0.4, 7.75] {
            let b: Vec<f64> = (0..160).map(|x| scene(x as f64 - s)).collect();
            let (got, c) = shift(&a, &b).unwrap();
            assert!((got - s).abs() < 0.15, "{s}: {got}");
            assert!(c > 0.9);
        }
        // Featureless pictures give nothing.
        assert_eq!(shift(&[5.0; 160], &[5.0; 160]), None);
    }

    #[test]
    fn the_profile_runs_left_to_right_in_the_upright_picture() {
        // A coded 8×4 frame whose upright view, after each rotation, must read the same ramp.
        let (w, h) = (8usize, 4usize);
        let ramp = |o: Orientation| -> Vec<f64> {
            // Build the coded frame from the upright one: upright (x', y') has value 10·x'.
            let (uw, uh) = if o.clockwise.is_multiple_of(180) {
                (w, h)
            } else {
                (h, w)
            };
            let mut coded = vec![0u8; w * h];
            for y in 0..h {
                for x in 0..w {
                    let (mut xu, _yu) = match o.clockwise {
                        90 => (h - 1 - y, x),
                        180 => (w - 1 - x, h - 1 - y),
                        270 => (y, w - 1 - x),
                        _ => (x, y),
                    };
                    if o.hflip {
                        xu = uw - 1 - xu;
                    }
                    coded[y * w + x] = (10 * xu) as u8;
                }
            }
            let _ = uh;
            profile(
                &Plane {
                    data: &coded,
                    stride: w,
                    width: w,
                    height: h,
                    bytes: 1,
                },
                o,
            )
        };
        for clockwise in [0, 90, 180, 270] {
            for hflip in [false, true] {
                let p = ramp(Orientation { clockwise, hflip });
                assert!(
                    p.windows(2).all(|x| x[1] > x[0]),
                    "{clockwise} {hflip}: {p:?}"
                );
            }
        }
    }
}
