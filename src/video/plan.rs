//! Planning a decode of only the frames the grid needs (`--decode needed`, docs/video.md), from
//! the packets alone (pure: no decoding). The frames chosen are those a full decode chooses:
//! the same nearest-pts rule ([`Sampler`]) runs over the presentation times that a full decode
//! outputs, which the packets give. Then each needed frame's reference chain is decoded:
//!
//! - **Segments** start at entry points, packets where decoding can start after a flush with no
//!   later picture referencing one before (an H.264 IDR, an HEVC IRAP, an MPEG-1/2/4 Part 2
//!   intra picture), and at packet 0, where a full decode starts too.
//! - **A run** decodes a segment from its entry through its last needed packet in decoding
//!   order; nothing is sent until the next run. Between runs the decoder is drained and
//!   flushed, except where the next run starts a clean cut ([`Run::drain`]).
//! - **A clean cut** is an H.264 IDR or an HEVC IDR (IDR_W_RADL, IDR_N_LP) that starts the
//!   next run, when every frame of the run before precedes every frame of the next in
//!   presentation order. An IDR empties the reference lists itself, and no picture after it
//!   in decoding order references one before it, so the decoder takes it after the skipped
//!   packets as it takes a stream cut there: the pictures it outputs do not depend on what it
//!   decoded before. Not flushing keeps the decoder's frame threads busy across the cut instead
//!   of idling while they empty. A CRA or BLA (whose RASL pictures reference the previous
//!   GOP), an MPEG intra picture and anything else are drained and flushed as before. If the
//!   decoder still outputs other frames than planned (for example an IDR whose
//!   no_output_of_prior_pics_flag drops frames still waiting for output), the decode pass
//!   notices and decodes the whole file instead.
//! - **Leading pictures** (later in decoding order than the entry, earlier in presentation
//!   order): HEVC RASL are not decodable from their CRA and are never referenced by trailing
//!   pictures, so a fresh entry does not send them; RADL are decodable. Any other leading
//!   picture (an H.264 or MPEG open GOP), or a needed RASL, makes the segment continue from the
//!   previous one, which is then decoded through its end, without a flush: the open-GOP
//!   fallback.
//! - **Non-reference pictures** that are not needed are not sent: H.264 access units whose
//!   slices all have nal_ref_idc 0, HEVC sub-layer non-reference pictures at the stream's
//!   highest TemporalId; only when the access unit holds nothing else but SEI, delimiters and
//!   filler.
//!
//! The decode pass checks that each run outputs exactly the frames planned ([`Run::frames`]);
//! otherwise it decodes the whole file instead.

use super::nal::{H264Unit, HevcUnit};
use super::sample::{Pick, Sampler};
use std::ops::Range;

/// What the planner may assume of a codec's references.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    H264,
    Hevc,
    /// MPEG-1, MPEG-2 and MPEG-4 Part 2 video: a P picture references the previous I or P
    /// picture, a B picture the two around it, so a key (intra) picture without leading
    /// pictures starts an independent segment.
    Mpeg,
    /// Anything else: only packet 0 is an entry (decode from the start through the last needed
    /// frame).
    Other,
}

/// What was read of a packet's content.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    Unknown,
    H264(H264Unit),
    Hevc(HevcUnit),
}

/// One packet of the video stream, in decoding order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    /// Presentation time, in the stream's time base.
    pub pts: Option<i64>,
    /// The container's key (sync sample) flag.
    pub key: bool,
    /// AV_PKT_FLAG_DISCARD (edit lists): decoded, but its frame is not output.
    pub discard: bool,
    pub unit: Unit,
}

/// Packets decoded without a flush between them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Run {
    pub packets: Range<usize>,
    /// The frames the run outputs, as indices into [`Plan::frames`], in presentation order.
    pub frames: Vec<usize>,
    /// Drain and flush the decoder after the run: false only when the next run starts at a
    /// clean cut (an IDR, with every frame of this run before every frame of the next).
    pub drain: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Per packet: send it to the decoder.
    pub send: Vec<bool>,
    pub runs: Vec<Run>,
    /// The presentation time of every frame a full decode outputs, in presentation order.
    pub frames: Vec<i64>,
    /// The wanted grid indices and the frame (index into `frames`) each takes.
    pub picks: Vec<(u32, usize)>,
    /// Grid indices that have a frame, wanted or not.
    pub grid_with_frame: Vec<u32>,
    /// Grid indices inside the video with no frame close enough.
    pub grid_without_frame: Vec<u32>,
}

impl Plan {
    pub fn packets_sent(&self) -> usize {
        self.send.iter().filter(|s| **s).count()
    }
}

/// Why `packets` cannot be planned from (the caller then decodes everything).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NoPlan {
    #[error("the video stream has no packets")]
    NoPackets,
    #[error("packet {packet} has no presentation time")]
    NoPresentationTime { packet: usize },
    #[error("packets {a} and {b} share the presentation time {pts}")]
    SharedPresentationTime { a: usize, b: usize, pts: i64 },
    #[error("no packet gives a frame")]
    NoFrame,
}

/// The plan for `packets` (decoding order) of a `codec` stream with time base `tb_s` seconds,
/// sampled at `fps` within `max_offset_s`, for the grid indices `want` holds. Err with the
/// reason when the packets cannot be planned from (the caller then decodes everything).
pub fn plan(
    packets: &[Packet],
    codec: Codec,
    tb_s: f64,
    fps: f64,
    max_offset_s: f64,
    want: impl Fn(u32) -> bool,
) -> Result<Plan, NoPlan> {
    let st = Stream::new(packets, codec)?;
    let order = st.presentation_order()?;
    let n = packets.len();
    let mut display = vec![None; n];
    for (d, &i) in order.iter().enumerate() {
        display[i] = Some(d);
    }
    // The grid's frames, by the rule a full decode applies as frames stream by.
    let t = |d: usize| st.pts[order[d]] as f64 * tb_s;
    let grid = sample_grid(t, order.len(), Sampler::new(fps, max_offset_s), want);
    let mut needed = vec![false; n];
    for &(_, d) in &grid.picks {
        needed[order[d]] = true;
    }
    let stops = st.segment_stops(&needed);
    let (send, mut runs) = st.runs(&needed, &stops);
    fill_run_frames(&mut runs, &send, &display);
    st.mark_clean_cuts(&mut runs);
    Ok(Plan {
        send,
        runs,
        frames: order.iter().map(|&i| st.pts[i]).collect(),
        picks: grid.picks,
        grid_with_frame: grid.with,
        grid_without_frame: grid.missing,
    })
}

/// The packets of a stream with what the planner reads of them: presentation times, picture
/// kinds and the segments their entry points start.
struct Stream<'a> {
    packets: &'a [Packet],
    codec: Codec,
    /// Per packet, its presentation time.
    pts: Vec<i64>,
    /// The highest HEVC TemporalId (None unless the codec is HEVC).
    max_tid: Option<u8>,
    /// The first packet of each segment.
    starts: Vec<usize>,
    /// Per packet, its segment (index into `starts`).
    seg: Vec<usize>,
}

impl<'a> Stream<'a> {
    /// The packets with their times and segments; Err when there are none or a time is missing.
    fn new(packets: &'a [Packet], codec: Codec) -> Result<Self, NoPlan> {
        let n = packets.len();
        if n == 0 {
            return Err(NoPlan::NoPackets);
        }
        let pts = packets
            .iter()
            .enumerate()
            .map(|(i, p)| p.pts.ok_or(NoPlan::NoPresentationTime { packet: i }))
            .collect::<Result<Vec<i64>, NoPlan>>()?;
        let mut st = Stream {
            packets,
            codec,
            pts,
            max_tid: None,
            starts: Vec::new(),
            seg: vec![0usize; n],
        };
        st.max_tid = (0..n)
            .filter_map(|i| st.hevc(i).map(|u| u.temporal_id))
            .max();
        st.starts = (0..n).filter(|&i| st.entry(i)).collect();
        for s in 0..st.starts.len() {
            let range = st.starts[s]..st.end(s);
            st.seg[range].fill(s);
        }
        Ok(st)
    }

    /// The number of packets.
    fn len(&self) -> usize {
        self.packets.len()
    }

    /// Packet `i`'s HEVC unit, when the stream is HEVC.
    fn hevc(&self, i: usize) -> Option<HevcUnit> {
        match self.packets[i].unit {
            Unit::Hevc(u) if self.codec == Codec::Hevc => Some(u),
            _ => None,
        }
    }

    /// Packet `i` is an entry point (see the module documentation), or packet 0.
    fn entry(&self, i: usize) -> bool {
        let p = &self.packets[i];
        i == 0
            || p.key
                && match (self.codec, p.unit) {
                    (Codec::H264, Unit::H264(u)) => u.idr,
                    (Codec::Hevc, Unit::Hevc(u)) => u.irap(),
                    (Codec::Mpeg, _) => true,
                    _ => false,
                }
    }

    /// Packet `i` is a non-reference picture and nothing else, so no other picture needs it.
    fn droppable(&self, i: usize) -> bool {
        match self.packets[i].unit {
            Unit::H264(u) if self.codec == Codec::H264 => !u.reference && !u.side_effects,
            Unit::Hevc(u) if self.codec == Codec::Hevc => {
                u.sub_layer_non_reference()
                    && Some(u.temporal_id) == self.max_tid
                    && !u.side_effects
            }
            _ => false,
        }
    }

    /// Packet `i` is an HEVC RASL picture.
    fn rasl(&self, i: usize) -> bool {
        self.hevc(i).is_some_and(|u| u.rasl())
    }

    /// Packet `i` is an HEVC RADL picture.
    fn radl(&self, i: usize) -> bool {
        self.hevc(i).is_some_and(|u| u.radl())
    }

    /// Packet `i` is an H.264 IDR or an HEVC IDR (IDR_W_RADL, IDR_N_LP), which can cut cleanly.
    fn idr(&self, i: usize) -> bool {
        match self.packets[i].unit {
            Unit::H264(u) if self.codec == Codec::H264 => u.idr,
            Unit::Hevc(u) if self.codec == Codec::Hevc => matches!(u.nal_type, 19 | 20),
            _ => false,
        }
    }

    /// One past the last packet of segment `s`.
    fn end(&self, s: usize) -> usize {
        self.starts.get(s + 1).copied().unwrap_or(self.len())
    }

    /// Packet `i` is a RASL of the first segment or of a BLA, which a full decode never outputs.
    fn never_output(&self, i: usize) -> bool {
        self.rasl(i)
            && (self.seg[i] == 0 || self.hevc(self.starts[self.seg[i]]).is_some_and(|u| u.bla()))
    }

    /// The packets a full decode outputs, in presentation order; Err if none or two share a pts.
    fn presentation_order(&self) -> Result<Vec<usize>, NoPlan> {
        let pts = &self.pts;
        let mut order: Vec<usize> = (0..self.len())
            .filter(|&i| !self.packets[i].discard && !self.never_output(i))
            .collect();
        order.sort_by_key(|&i| pts[i]);
        if let Some(w) = order.windows(2).find(|w| pts[w[0]] == pts[w[1]]) {
            return Err(NoPlan::SharedPresentationTime {
                a: w[0],
                b: w[1],
                pts: pts[w[0]],
            });
        }
        if order.is_empty() {
            return Err(NoPlan::NoFrame);
        }
        Ok(order)
    }

    /// Where each segment's decoding stops; one that continues the one before makes it go to its
    /// end (hence last segment first).
    fn segment_stops(&self, needed: &[bool]) -> Stops {
        let (pts, starts) = (&self.pts, &self.starts);
        let mut to_end = vec![false; starts.len()];
        let mut stop: Vec<Option<usize>> = vec![None; starts.len()];
        let mut continues = vec![false; starts.len()];
        for s in (0..starts.len()).rev() {
            let last_needed = (starts[s]..self.end(s)).rev().find(|&i| needed[i]);
            stop[s] = if to_end[s] {
                Some(self.end(s) - 1)
            } else {
                last_needed
            };
            let Some(last) = stop[s] else { continue };
            if s == 0 {
                continue;
            }
            let e = starts[s];
            let unsafe_leading = (e..=last).any(|i| {
                pts[i] < pts[e] && !self.rasl(i) && !self.radl(i) && !self.never_output(i)
            });
            let needs_rasl = (e..=last).any(|i| needed[i] && self.rasl(i));
            if unsafe_leading || needs_rasl {
                continues[s] = true;
                to_end[s - 1] = true;
            }
        }
        Stops { stop, continues }
    }

    /// Which packets to send, and the runs they form (frames not yet filled in, all drained).
    fn runs(&self, needed: &[bool], stops: &Stops) -> (Vec<bool>, Vec<Run>) {
        let mut send = vec![false; self.len()];
        let mut runs: Vec<Run> = Vec::new();
        for (s, &start) in self.starts.iter().enumerate() {
            let Some(last) = stops.stop[s] else { continue };
            let adjacent = runs.last().is_some_and(|r| r.packets.end == start);
            let fresh = !stops.continues[s] && !adjacent;
            for i in start..=last {
                send[i] = (needed[i] || !self.droppable(i))
                    && !(self.rasl(i) && (fresh || self.never_output(i)));
            }
            match runs.last_mut() {
                Some(r) if !fresh => r.packets.end = last + 1,
                _ => runs.push(Run {
                    packets: start..last + 1,
                    frames: Vec::new(),
                    drain: true,
                }),
            }
        }
        (send, runs)
    }

    /// Clears `drain` before each run that starts a clean cut ([`Run::drain`]).
    fn mark_clean_cuts(&self, runs: &mut [Run]) {
        for k in 1..runs.len() {
            let (before, after) = runs.split_at_mut(k);
            let (prev, next) = (&mut before[k - 1], &after[0]);
            let ordered = match (prev.frames.last(), next.frames.first()) {
                (Some(a), Some(b)) => a < b,
                _ => false,
            };
            prev.drain = !(ordered && self.idr(next.packets.start));
        }
    }
}

/// Where each segment's decoding stops ([`Stream::segment_stops`]).
struct Stops {
    /// Per segment, its last packet to decode (None: the segment is not decoded).
    stop: Vec<Option<usize>>,
    /// Per segment, it continues the run of the segment before, without a flush.
    continues: Vec<bool>,
}

/// The grid indices a full decode samples, and the frames it takes.
struct Grid {
    /// The wanted grid indices and the frame (index in presentation order) each takes.
    picks: Vec<(u32, usize)>,
    /// Grid indices that have a frame, wanted or not.
    with: Vec<u32>,
    /// Grid indices inside the video with no frame close enough.
    missing: Vec<u32>,
}

/// The grid `sampler` picks from `frames` frames at times `t(d)` (s), as a full decode does.
fn sample_grid(
    t: impl Fn(usize) -> f64,
    frames: usize,
    mut sampler: Sampler,
    want: impl Fn(u32) -> bool,
) -> Grid {
    let (mut picks, mut with, mut out) = (Vec::new(), Vec::new(), Vec::new());
    for d in 0..frames {
        out.clear();
        sampler.on_frame(d.checked_sub(1).map(&t), t(d), &mut out);
        for &(k, pick) in &out {
            with.push(k);
            if want(k) {
                picks.push((k, if pick == Pick::Prev { d - 1 } else { d }));
            }
        }
    }
    out.clear();
    let last = frames - 1;
    sampler.on_end(Some(t(last)), &mut out);
    for &(k, _) in &out {
        with.push(k);
        if want(k) {
            picks.push((k, last));
        }
    }
    Grid {
        picks,
        with,
        missing: sampler.missing,
    }
}

/// Sets each run's frames: its sent packets' presentation-order indices (`display`), sorted.
fn fill_run_frames(runs: &mut [Run], send: &[bool], display: &[Option<usize>]) {
    for r in runs {
        r.frames = r
            .packets
            .clone()
            .filter(|&i| send[i])
            .filter_map(|i| display[i])
            .collect();
        r.frames.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An H.264 packet: `kind` is 'I' (IDR key), 'i' (non-IDR key), 'P', 'B' (reference B) or
    /// 'b' (non-reference B); pts in frames.
    fn h264(kind: char, pts: i64) -> Packet {
        Packet {
            pts: Some(pts),
            key: matches!(kind, 'I' | 'i'),
            discard: false,
            unit: Unit::H264(H264Unit {
                idr: kind == 'I',
                reference: kind != 'b',
                side_effects: kind == 'I',
            }),
        }
    }

    /// Decoding order from a string of "kind pts" pairs.
    fn stream(s: &str, make: fn(char, i64) -> Packet) -> Vec<Packet> {
        s.split_whitespace()
            .map(|w| make(w.chars().next().unwrap(), w[1..].parse().unwrap()))
            .collect()
    }

    /// Plans at 30 fps (tb 1/30) sampled at 2 fps, every grid index wanted.
    fn plan30(p: &[Packet], codec: Codec) -> Plan {
        plan(p, codec, 1.0 / 30.0, 2.0, 0.1, |_| true).unwrap()
    }

    /// Simulates the decoder over the plan: which frames (pts) would be decoded correctly,
    /// assuming references as `refs` gives them (packet index → packet indices it needs), and
    /// checks every pick is among them and every needed reference was sent in the same run.
    fn check_references(p: &[Packet], plan: &Plan, refs: impl Fn(usize) -> Vec<usize>) {
        let run_of = |i: usize| plan.runs.iter().position(|r| r.packets.contains(&i));
        let pts_index = |pts: i64| p.iter().position(|q| q.pts == Some(pts)).unwrap();
        for &(k, d) in &plan.picks {
            let i = pts_index(plan.frames[d]);
            assert!(plan.send[i], "grid {k}: packet {i} not sent");
            let mut stack = vec![i];
            while let Some(j) = stack.pop() {
                for r in refs(j) {
                    assert!(plan.send[r], "grid {k}: {j} needs {r}, not sent");
                    assert_eq!(run_of(r), run_of(i), "grid {k}: {r} decoded in another run");
                    stack.push(r);
                }
            }
        }
    }

    /// Brute-force nearest frame per grid time (the full decode's choice).
    fn nearest(frames: &[i64], k: u32) -> Option<i64> {
        let g = k as f64 / 2.0;
        frames
            .iter()
            .copied()
            .min_by(|a, b| {
                ((*a as f64 / 30.0) - g)
                    .abs()
                    .total_cmp(&((*b as f64 / 30.0) - g).abs())
            })
            .filter(|f| (*f as f64 / 30.0 - g).abs() <= 0.1)
    }

    #[test]
    fn ip_gops_decode_from_each_keyframe_through_the_needed_frame() {
        // 1 s GOPs at 30 fps, I/P only: 3 s.
        let p: Vec<Packet> = (0..90)
            .map(|i| h264(if i % 30 == 0 { 'I' } else { 'P' }, i))
            .collect();
        let plan = plan30(&p, Codec::H264);
        // Grid 0..=6 (0 to 3 s; 3.0 s takes the last frame, 2.967 s).
        let got: Vec<(u32, i64)> = plan
            .picks
            .iter()
            .map(|&(k, d)| (k, plan.frames[d]))
            .collect();
        let want: Vec<(u32, i64)> = (0..=6)
            .map(|k| (k, nearest(&plan.frames, k).unwrap()))
            .collect();
        assert_eq!(got, want);
        let runs: Vec<Range<usize>> = plan.runs.iter().map(|r| r.packets.clone()).collect();
        // Each GOP through its frame at +0.5 s; the last GOP through its last frame.
        assert_eq!(runs, vec![0..16, 30..46, 60..90]);
        // P frames reference the frame before.
        check_references(
            &p,
            &plan,
            |i| if i % 30 == 0 { vec![] } else { vec![i - 1] },
        );
        assert_eq!(plan.runs[0].frames, (0..16).collect::<Vec<_>>());
    }

    #[test]
    fn non_reference_b_frames_are_not_sent_unless_needed() {
        // IDR every 20 frames, pattern I P B b b (decode order), pts in display order.
        let mut s = String::new();
        for g in 0..3 {
            let o = g * 20;
            s += &format!("I{o} ");
            for m in 0..4 {
                // P at a+4, then B a+2 (reference), b a+1, b a+3.
                let a = o + 4 * m;
                s += &format!("P{} B{} b{} b{} ", a + 4, a + 2, a + 1, a + 3);
            }
            s += &format!("P{} P{} P{} ", o + 17, o + 18, o + 19);
        }
        let p = stream(&s, h264);
        let plan = plan30(&p, Codec::H264);
        for &(k, d) in &plan.picks {
            assert_eq!(Some(plan.frames[d]), nearest(&plan.frames, k), "grid {k}");
        }
        // Every unsent packet is a non-reference B that no grid time takes.
        let picked: Vec<i64> = plan.picks.iter().map(|&(_, d)| plan.frames[d]).collect();
        let mut skipped_b = 0;
        for (i, q) in p.iter().enumerate() {
            let in_run = plan.runs.iter().any(|r| r.packets.contains(&i));
            if in_run && !plan.send[i] {
                assert!(matches!(q.unit, Unit::H264(u) if !u.reference), "{i}");
                assert!(!picked.contains(&q.pts.unwrap()));
                skipped_b += 1;
            }
        }
        assert!(skipped_b > 0);
        // A needed non-reference B (15 → grid 1 at 0.5 s) is sent.
        let i15 = p.iter().position(|q| q.pts == Some(15)).unwrap();
        assert!(plan.send[i15] && matches!(p[i15].unit, Unit::H264(u) if !u.reference));
        // B frames reference the P before and after them in decoding order.
        check_references(&p, &plan, |i| {
            let idr = (0..=i).rev().find(|&j| p[j].key).unwrap();
            (idr..i)
                .rev()
                .filter(|&j| matches!(p[j].unit, Unit::H264(u) if u.reference))
                .take(2)
                .collect()
        });
        // Each run's frames are the sent packets' frames, in presentation order.
        for r in &plan.runs {
            assert!(r.frames.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn an_h264_open_gop_continues_from_the_previous_one() {
        // IDR, then a non-IDR key I at 30 whose leading b 28, 29 reference the P at 27.
        let mut s = String::from("I0 ");
        for i in 1..28 {
            s += &format!("P{i} ");
        }
        s += "i30 b28 b29 ";
        for i in 31..60 {
            s += &format!("P{i} ");
        }
        let p = stream(&s, h264);
        let plan = plan30(&p, Codec::H264);
        // The non-IDR key is no entry: one run from packet 0.
        assert_eq!(plan.runs.len(), 1);
        assert_eq!(plan.runs[0].packets.start, 0);
        // Same structure with the I at 30 marked IDR, but the leading pictures kept: a segment
        // with leading pictures of unknown kind makes it continue from the previous one.
        let mut q = p.clone();
        q[28] = h264('I', 30);
        let plan = plan30(&q, Codec::H264);
        assert_eq!(plan.runs.len(), 1, "{:?}", plan.runs);
        assert!(plan.runs[0].packets.end > 28);
    }

    /// An HEVC packet: 'C' CRA (key), 'R' TRAIL_R, 'n' TRAIL_N, 'S' RASL_N, 'D' RADL_R.
    fn hevc(kind: char, pts: i64) -> Packet {
        let nal_type = match kind {
            'C' => 21,
            'R' => 1,
            'n' => 0,
            'S' => 8,
            'D' => 7,
            _ => panic!("{kind}"),
        };
        Packet {
            pts: Some(pts),
            key: kind == 'C',
            discard: false,
            unit: Unit::Hevc(HevcUnit {
                nal_type,
                temporal_id: 0,
                side_effects: kind == 'C',
            }),
        }
    }

    /// CRA every 30 frames with two RASL leading pictures before each later CRA.
    fn hevc_open(gops: i64) -> Vec<Packet> {
        let mut s = String::new();
        for g in 0..gops {
            let o = g * 30;
            s += &format!("C{o} ");
            if g > 0 {
                s += &format!("S{} S{} ", o - 2, o - 1);
            }
            for i in o + 1..o + 28 {
                s += &format!("{}{i} ", if i % 2 == 0 { 'n' } else { 'R' });
            }
            if g == gops - 1 {
                s += &format!("R{} R{} ", o + 28, o + 29);
            }
        }
        stream(&s, hevc)
    }

    #[test]
    fn hevc_cra_entries_skip_their_rasl_and_non_reference_pictures() {
        let p = hevc_open(3);
        let plan = plan30(&p, Codec::Hevc);
        // Frames at 0, 15, 30, 45, 60, 75 (RASL at 28/29, 58/59 are frames of a full decode).
        assert!(plan.frames.contains(&28) && plan.frames.contains(&59));
        let runs: Vec<usize> = plan.runs.iter().map(|r| r.packets.start).collect();
        assert_eq!(runs.len(), 3, "{:?}", plan.runs);
        for r in &plan.runs {
            for i in r.packets.clone() {
                let Unit::Hevc(u) = p[i].unit else { panic!() };
                if u.rasl() {
                    assert!(!plan.send[i], "a fresh CRA does not send its RASL");
                }
            }
        }
        // TRAIL_N at the highest (only) TemporalId are not sent unless needed.
        assert!(p
            .iter()
            .enumerate()
            .any(|(i, q)| !plan.send[i] && q.pts.unwrap() < 15 && q.pts.unwrap() % 2 == 0));
        // The same TRAIL_N with a picture at TemporalId 1 in the stream are kept.
        let mut q = p.clone();
        if let Unit::Hevc(u) = &mut q[5].unit {
            u.temporal_id = 1;
        }
        let plan1 = plan30(&q, Codec::Hevc);
        for (i, x) in q.iter().enumerate() {
            if matches!(x.unit, Unit::Hevc(u) if u.temporal_id == 0 && u.nal_type == 0)
                && plan1
                    .runs
                    .iter()
                    .any(|r| r.packets.start <= i && i < r.packets.end)
            {
                assert!(plan1.send[i], "{i}");
            }
        }
    }

    #[test]
    fn a_needed_rasl_picture_decodes_the_previous_gop_to_its_end() {
        // Sampled at 1/0.9667 s so that a grid time lands on the RASL at 29.
        let p = hevc_open(2);
        let g = 29.0 / 30.0;
        let got = plan(&p, Codec::Hevc, 1.0 / 30.0, 1.0 / g, 0.01, |_| true).unwrap();
        let plan = got;
        let d29 = plan.frames.iter().position(|&f| f == 29).unwrap();
        assert!(
            plan.picks.iter().any(|&(_, d)| d == d29),
            "{:?}",
            plan.picks
        );
        assert_eq!(plan.runs.len(), 1);
        let i29 = p.iter().position(|q| q.pts == Some(29)).unwrap();
        assert!(plan.send[i29]);
        // The whole first GOP's reference pictures are sent.
        for (i, q) in p.iter().enumerate().take(28) {
            if matches!(q.unit, Unit::Hevc(u) if u.nal_type == 1 || u.irap()) {
                assert!(plan.send[i], "{i}");
            }
        }
    }

    #[test]
    fn a_stream_without_a_keyframe_at_the_start_decodes_from_packet_0() {
        // P frames first (a cut file), IDR at 30.
        let p: Vec<Packet> = (0..60)
            .map(|i| h264(if i == 30 { 'I' } else { 'P' }, i))
            .collect();
        let plan = plan30(&p, Codec::H264);
        let runs: Vec<Range<usize>> = plan.runs.iter().map(|r| r.packets.clone()).collect();
        assert_eq!(runs, vec![0..16, 30..60]);
    }

    #[test]
    fn discarded_packets_are_decoded_but_give_no_frame() {
        // An edit list starting at 10: packets 0..10 are sent as references, not output.
        let mut p: Vec<Packet> = (0..40)
            .map(|i| h264(if i == 0 { 'I' } else { 'P' }, i - 10))
            .collect();
        for q in &mut p[..10] {
            q.discard = true;
        }
        let plan = plan30(&p, Codec::H264);
        assert_eq!(plan.frames[0], 0);
        assert_eq!(plan.frames.len(), 30);
        assert!(plan.send[..10].iter().all(|s| *s));
        assert!(plan.runs[0].frames.iter().all(|&d| plan.frames[d] >= 0));
    }

    #[test]
    fn unplannable_streams_are_refused_with_a_reason() {
        let mut p: Vec<Packet> = (0..10).map(|i| h264('P', i)).collect();
        p[3].pts = None;
        let e = plan(&p, Codec::H264, 1.0 / 30.0, 2.0, 0.1, |_| true).unwrap_err();
        assert_eq!(e, NoPlan::NoPresentationTime { packet: 3 });
        assert!(e.to_string().contains("packet 3"), "{e}");
        p[3].pts = Some(2);
        let e = plan(&p, Codec::H264, 1.0 / 30.0, 2.0, 0.1, |_| true).unwrap_err();
        assert!(
            matches!(e, NoPlan::SharedPresentationTime { pts: 2, .. }),
            "{e}"
        );
        assert_eq!(
            plan(&[], Codec::H264, 1.0, 2.0, 0.1, |_| true).unwrap_err(),
            NoPlan::NoPackets
        );
    }

    #[test]
    fn an_unknown_codec_decodes_from_the_start_through_the_last_needed_frame() {
        let p: Vec<Packet> = (0..90)
            .map(|i| Packet {
                pts: Some(i),
                key: i % 30 == 0,
                discard: false,
                unit: Unit::Unknown,
            })
            .collect();
        let other = plan(&p, Codec::Other, 1.0 / 30.0, 2.0, 0.1, |k| k <= 2).unwrap();
        let runs: Vec<Range<usize>> = other.runs.iter().map(|r| r.packets.clone()).collect();
        assert_eq!(runs, vec![0..31]);
        // MPEG: each key picture without leading pictures is an entry.
        let mpeg = plan(&p, Codec::Mpeg, 1.0 / 30.0, 2.0, 0.1, |k| k <= 2).unwrap();
        let runs: Vec<Range<usize>> = mpeg.runs.iter().map(|r| r.packets.clone()).collect();
        assert_eq!(runs, vec![0..16, 30..31]);
    }

    #[test]
    fn runs_chain_across_an_idr_and_drain_before_a_cra_or_a_non_idr_key() {
        // 10-frame IDR GOPs of I/P (a GoPro's): every run but the last chains into the next.
        let p: Vec<Packet> = (0..60)
            .map(|i| h264(if i % 10 == 0 { 'I' } else { 'P' }, i))
            .collect();
        let idr = plan30(&p, Codec::H264);
        assert!(idr.runs.len() > 2);
        let drains: Vec<bool> = idr.runs.iter().map(|r| r.drain).collect();
        let mut want = vec![false; idr.runs.len()];
        *want.last_mut().unwrap() = true;
        assert_eq!(drains, want);
        // The chained runs' frames follow each other in presentation order.
        let chained: Vec<usize> = idr.runs.iter().flat_map(|r| r.frames.clone()).collect();
        assert!(chained.windows(2).all(|w| w[0] < w[1]));

        // The same with non-IDR keyframes: none is an entry, so one run from packet 0, drained.
        let p: Vec<Packet> = (0..60)
            .map(|i| match i {
                0 => h264('I', 0),
                _ if i % 10 == 0 => h264('i', i),
                _ => h264('P', i),
            })
            .collect();
        let key = plan30(&p, Codec::H264);
        assert_eq!(key.runs.len(), 1);
        assert!(key.runs[0].drain);

        // HEVC CRA entries: every run drains.
        let p: Vec<Packet> = (0..60)
            .map(|i| hevc(if i % 10 == 0 { 'C' } else { 'R' }, i))
            .collect();
        let cra = plan30(&p, Codec::Hevc);
        assert!(cra.runs.len() > 2 && cra.runs.iter().all(|r| r.drain));
    }
}
