//! 8-bit grayscale pictures: display rotation, centre crop, PNG encoding.

use crate::error::{Error, Result};
use std::path::Path;

/// A grayscale picture, row-major, no padding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Gray {
    pub width: usize,
    pub height: usize,
    pub data: Vec<u8>,
}

impl Gray {
    pub fn new(width: usize, height: usize) -> Gray {
        Gray {
            width,
            height,
            data: vec![0; width * height],
        }
    }
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.data[y * self.width + x]
    }
}

/// How the container says to turn decoded frames for display, as ffmpeg's autorotate does:
/// clockwise quarter turns, then an optional horizontal flip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Orientation {
    /// 0, 90, 180 or 270 degrees clockwise.
    pub clockwise: u16,
    pub hflip: bool,
}

/// Reads a display matrix (nine 32-bit integers, 16.16 fixed point except the last column, as
/// in libavutil/display.h) into the turn that shows frames upright. Angles are rounded to
/// quarter turns, as ffmpeg's autorotate does.
pub fn orientation_from_display_matrix(m: &[i32; 9]) -> Orientation {
    let conv = |v: i32| v as f64 / 65536.0;
    let scale0 = conv(m[0]).hypot(conv(m[3]));
    let scale1 = conv(m[1]).hypot(conv(m[4]));
    if scale0 == 0.0 || scale1 == 0.0 {
        return Orientation::default();
    }
    // av_display_rotation_get: counter-clockwise rotation of the matrix.
    let ccw = -(conv(m[1]) / scale1)
        .atan2(conv(m[0]) / scale0)
        .to_degrees();
    // ffmpeg turns the frame by theta = -rotation, clockwise.
    let theta = (-ccw).round().rem_euclid(360.0);
    let quarter = (((theta + 45.0) / 90.0).floor() as u16 % 4) * 90;
    let det = conv(m[0]) * conv(m[4]) - conv(m[1]) * conv(m[3]);
    Orientation {
        clockwise: quarter,
        hflip: det < 0.0,
    }
}

/// Turns a picture clockwise by a multiple of 90°, then flips it horizontally if asked.
pub fn orient(p: &Gray, o: Orientation) -> Gray {
    let (w, h) = (p.width, p.height);
    let mut out = match o.clockwise {
        90 => {
            let mut q = Gray::new(h, w);
            for y in 0..h {
                for x in 0..w {
                    q.data[x * h + (h - 1 - y)] = p.get(x, y);
                }
            }
            q
        }
        180 => Gray {
            width: w,
            height: h,
            data: p.data.iter().rev().copied().collect(),
        },
        270 => {
            let mut q = Gray::new(h, w);
            for y in 0..h {
                for x in 0..w {
                    q.data[(w - 1 - x) * h + y] = p.get(x, y);
                }
            }
            q
        }
        _ => p.clone(),
    };
    if o.hflip {
        for row in out.data.chunks_mut(out.width) {
            row.reverse();
        }
    }
    out
}

/// The centred `side`×`side` square of a picture at least that large in both dimensions.
pub fn centre_crop(p: &Gray, side: usize) -> Gray {
    let x0 = (p.width - side) / 2;
    let y0 = (p.height - side) / 2;
    let mut q = Gray::new(side, side);
    for y in 0..side {
        let src = (y0 + y) * p.width + x0;
        q.data[y * side..(y + 1) * side].copy_from_slice(&p.data[src..src + side]);
    }
    q
}

/// Encodes a picture as an 8-bit grayscale PNG. Deterministic for a given picture.
pub fn png(p: &Gray, path_for_errors: &Path) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::with_capacity(p.data.len());
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Default,
        image::codecs::png::FilterType::Adaptive,
    )
    .write_image(
        &p.data,
        p.width as u32,
        p.height as u32,
        image::ExtendedColorType::L8,
    )
    .map_err(|e| Error::write_doing(path_for_errors, "PNG encoding", e))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pic() -> Gray {
        // 3 wide, 2 high:  1 2 3 / 4 5 6
        Gray {
            width: 3,
            height: 2,
            data: vec![1, 2, 3, 4, 5, 6],
        }
    }

    #[test]
    fn quarter_turns() {
        let cw = orient(
            &pic(),
            Orientation {
                clockwise: 90,
                hflip: false,
            },
        );
        assert_eq!((cw.width, cw.height), (2, 3));
        assert_eq!(cw.data, vec![4, 1, 5, 2, 6, 3]);
        let ccw = orient(
            &pic(),
            Orientation {
                clockwise: 270,
                hflip: false,
            },
        );
        assert_eq!(ccw.data, vec![3, 6, 2, 5, 1, 4]);
        let half = orient(
            &pic(),
            Orientation {
                clockwise: 180,
                hflip: false,
            },
        );
        assert_eq!(half.data, vec![6, 5, 4, 3, 2, 1]);
        let flip = orient(
            &pic(),
            Orientation {
                clockwise: 0,
                hflip: true,
            },
        );
        assert_eq!(flip.data, vec![3, 2, 1, 6, 5, 4]);
    }

    /// A display matrix whose rotation, as ffprobe reports it (av_display_rotation_get), is
    /// `ccw` degrees counter-clockwise.
    fn matrix(ccw: f64) -> [i32; 9] {
        let (s, c) = ccw.to_radians().sin_cos();
        let fp = |v: f64| (v * 65536.0).round() as i32;
        [fp(c), fp(-s), 0, fp(s), fp(c), 0, 0, 0, 1 << 30]
    }

    #[test]
    fn display_matrix_quarter_turns() {
        // What FFmpeg 5.1 writes for `-metadata:s:v:0 rotate=90`; ffprobe says rotation=90.
        let rotate90 = [0, -65536, 0, 65536, 0, 0, 0, 0, 1 << 30];
        assert_eq!(matrix(90.0), rotate90);
        assert_eq!(orientation_from_display_matrix(&rotate90).clockwise, 270);
        // An iPhone portrait clip (ffprobe: rotation=-90) is shown turned 90° clockwise.
        assert_eq!(
            orientation_from_display_matrix(&matrix(-90.0)).clockwise,
            90
        );
        assert_eq!(
            orientation_from_display_matrix(&matrix(180.0)).clockwise,
            180
        );
        assert_eq!(orientation_from_display_matrix(&matrix(0.0)).clockwise, 0);
        assert!(!orientation_from_display_matrix(&matrix(90.0)).hflip);
        // A mirrored matrix (negative determinant) is flipped.
        let mut mirrored = matrix(0.0);
        mirrored[0] = -mirrored[0];
        assert!(orientation_from_display_matrix(&mirrored).hflip);
        assert_eq!(
            orientation_from_display_matrix(&[0; 9]),
            Orientation::default()
        );
    }

    #[test]
    fn crop_takes_the_centre() {
        let p = Gray {
            width: 4,
            height: 2,
            data: vec![1, 2, 3, 4, 5, 6, 7, 8],
        };
        assert_eq!(centre_crop(&p, 2).data, vec![2, 3, 6, 7]);
    }

    #[test]
    fn png_round_trips() {
        let p = Gray {
            width: 4,
            height: 3,
            data: (0..12).map(|v| v * 20).collect(),
        };
        let bytes = png(&p, Path::new("x")).unwrap();
        let back = image::load_from_memory(&bytes).unwrap().into_luma8();
        assert_eq!(back.as_raw(), &p.data);
    }
}
