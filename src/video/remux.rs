//! Joins the video streams of consecutive files (a camera's chapters) into one MP4 without
//! re-encoding: packets are copied, each file's timestamps offset by the end of the ones
//! before, so that the joined video's media time runs on across chapter boundaries.

use crate::error::{Error, Location, Problem, Result};
use ffmpeg_next as ff;
use std::path::{Path, PathBuf};

fn bad(path: &Path, problem: Problem) -> Error {
    Error::input(
        Location::file(path),
        problem,
        "pass the camera's original chapter files",
    )
}

/// Writes the video stream of `inputs`, one after the other, to `out` (an `.mp4`). Returns
/// each input's media offset in the joined video (s). All inputs must share a codec and size.
pub fn concat_video(inputs: &[PathBuf], out: &Path) -> Result<Vec<f64>> {
    ff::init().map_err(|e| Error::write_doing(out, "ffmpeg failed to initialise", e))?;
    let mut octx = ff::format::output(&out)
        .map_err(|e| Error::write_doing(out, "cannot create the MP4", e))?;
    let mut offsets = Vec::new();
    let mut first: Option<(ff::codec::Id, u32, u32)> = None;
    let mut next_start: i64 = 0; // in the output time base
    let mut out_tb = ff::Rational(1, 90_000);
    for (k, path) in inputs.iter().enumerate() {
        let mut ictx = ff::format::input(path)
            .map_err(|e| bad(path, Problem::unreadable("a readable video container", e)))?;
        let ist = ictx
            .streams()
            .best(ff::media::Type::Video)
            .ok_or_else(|| bad(path, Problem::lacks("video stream")))?;
        let (index, in_tb, par) = (ist.index(), ist.time_base(), ist.parameters());
        let shape = {
            let p = unsafe { &*par.as_ptr() };
            (par.id(), p.width as u32, p.height as u32)
        };
        match first {
            None => {
                let mut ost = octx
                    .add_stream(ff::encoder::find(ff::codec::Id::None))
                    .map_err(|e| Error::write_doing(out, "cannot add the video stream", e))?;
                ost.set_parameters(par);
                ost.set_time_base(in_tb);
                octx.write_header()
                    .map_err(|e| Error::write_doing(out, "cannot write the MP4 header", e))?;
                out_tb = octx.stream(0).expect("added").time_base();
                first = Some(shape);
            }
            Some(f) if f != shape => {
                return Err(bad(
                    path,
                    Problem::value_noted(
                        "its video",
                        format!("{:?} {}x{}", shape.0, shape.1, shape.2),
                        "so the chapters are not one recording",
                        format!("{:?} {}x{}, as the first chapter's", f.0, f.1, f.2),
                    ),
                ))
            }
            Some(_) => {}
        }
        offsets.push(next_start as f64 * f64::from(out_tb));
        let base = next_start;
        let mut end = base;
        for (stream, mut packet) in ictx.packets() {
            if stream.index() != index {
                continue;
            }
            packet.rescale_ts(in_tb, out_tb);
            let shift = |v: Option<i64>| v.map(|x| x + base);
            let (pts, dts) = (shift(packet.pts()), shift(packet.dts()));
            packet.set_pts(pts);
            packet.set_dts(dts);
            if let Some(p) = pts {
                end = end.max(p + packet.duration().max(0));
            }
            packet.set_stream(0);
            packet.set_position(-1);
            packet.write_interleaved(&mut octx).map_err(|e| {
                bad(
                    path,
                    Problem::unreadable(format!("a packet of chapter {} that copies", k + 1), e),
                )
            })?;
        }
        next_start = end;
    }
    if first.is_none() {
        return Err(bad(out, Problem::lacks("input files")));
    }
    octx.write_trailer()
        .map_err(|e| Error::write_doing(out, "cannot finish the MP4", e))?;
    Ok(offsets)
}
