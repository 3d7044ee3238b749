//! Just enough of H.264 and HEVC access units to plan a decode (`video::plan`): the NAL unit
//! headers of one packet, read without decoding. A packet is either length-prefixed NAL units
//! (MP4/MOV: avcC, hvcC) or an Annex B byte stream (MPEG-TS, raw).

/// How the NAL units of a packet are delimited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// Each NAL unit is preceded by its length, big-endian, in this many bytes (1, 2 or 4).
    Length(usize),
    /// NAL units follow start codes (00 00 01).
    AnnexB,
}

impl Framing {
    /// The framing of a stream from its codec extradata: avcC / hvcC records give the length
    /// size; empty extradata or extradata that starts with a start code means Annex B.
    pub fn of(hevc: bool, extradata: &[u8]) -> Framing {
        let annex_b = extradata.starts_with(&[0, 0, 1]) || extradata.starts_with(&[0, 0, 0, 1]);
        if extradata.is_empty() || annex_b {
            return Framing::AnnexB;
        }
        let byte = if hevc { 21 } else { 4 };
        match extradata.get(byte) {
            Some(b) if hevc || extradata[0] == 1 => Framing::Length(((b & 3) + 1) as usize),
            _ => Framing::AnnexB,
        }
    }
}

/// The NAL units of a packet, header bytes first. None when the lengths run past the packet.
fn units(data: &[u8], framing: Framing) -> Option<Vec<&[u8]>> {
    let mut out = Vec::new();
    match framing {
        Framing::Length(n) => {
            let mut i = 0;
            while i < data.len() {
                let len = data
                    .get(i..i + n)?
                    .iter()
                    .fold(0usize, |a, &b| (a << 8) | b as usize);
                i += n;
                let unit = data.get(i..i + len)?;
                if unit.is_empty() {
                    return None;
                }
                out.push(unit);
                i += len;
            }
        }
        Framing::AnnexB => {
            let starts: Vec<usize> = data
                .windows(3)
                .enumerate()
                .filter(|(_, w)| *w == [0, 0, 1])
                .map(|(i, _)| i + 3)
                .collect();
            for (j, &s) in starts.iter().enumerate() {
                let end = starts.get(j + 1).map_or(data.len(), |&e| e - 3);
                if s < end {
                    out.push(&data[s..end]);
                }
            }
        }
    }
    (!out.is_empty()).then_some(out)
}

/// An H.264 access unit's facts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct H264Unit {
    /// The first slice is an IDR slice (nal_unit_type 5): decoding can start here, and no later
    /// picture references one before it.
    pub idr: bool,
    /// Some slice has nal_ref_idc ≠ 0: the picture may be referenced.
    pub reference: bool,
    /// It holds a NAL unit other than slices, SEI, access unit delimiters and filler (a
    /// parameter set, an end of sequence…): not sending it could change the decoder's state.
    pub side_effects: bool,
}

/// The facts of one H.264 access unit; None when it cannot be parsed or has no slice.
pub fn h264(data: &[u8], framing: Framing) -> Option<H264Unit> {
    let mut first_vcl = None;
    let (mut reference, mut side_effects) = (false, false);
    for u in units(data, framing)? {
        let (ref_idc, kind) = ((u[0] >> 5) & 3, u[0] & 0x1f);
        match kind {
            1..=5 => {
                first_vcl.get_or_insert(kind);
                reference |= ref_idc != 0;
            }
            6 | 9 | 12 => {}
            _ => side_effects = true,
        }
    }
    Some(H264Unit {
        idr: first_vcl? == 5,
        reference,
        side_effects,
    })
}

/// An HEVC access unit's facts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HevcUnit {
    /// nal_unit_type of the first slice (0–31).
    pub nal_type: u8,
    /// TemporalId of the picture (the highest of its slices').
    pub temporal_id: u8,
    /// It holds a NAL unit other than base-layer slices, SEI, access unit delimiters and filler
    /// (a parameter set, end of sequence, a slice of another layer…).
    pub side_effects: bool,
}

impl HevcUnit {
    /// An intra random access point (BLA, IDR, CRA): decoding can start here.
    pub fn irap(&self) -> bool {
        (16..=23).contains(&self.nal_type)
    }
    /// A random access skipped leading picture: it may reference pictures before its IRAP, is
    /// not decodable when decoding starts at that IRAP, and no trailing picture references it.
    pub fn rasl(&self) -> bool {
        matches!(self.nal_type, 8 | 9)
    }
    /// A random access decodable leading picture: it references only its IRAP and other RADL.
    pub fn radl(&self) -> bool {
        matches!(self.nal_type, 6 | 7)
    }
    /// A sub-layer non-reference picture (TRAIL_N, TSA_N, STSA_N, RADL_N, RASL_N, the reserved
    /// _N types): no later picture of the same temporal sub-layer references it.
    pub fn sub_layer_non_reference(&self) -> bool {
        self.nal_type <= 14 && self.nal_type.is_multiple_of(2)
    }
    /// A broken link access picture: its RASL pictures are never output.
    pub fn bla(&self) -> bool {
        (16..=18).contains(&self.nal_type)
    }
}

/// The facts of one HEVC access unit; None when it cannot be parsed or has no base-layer slice.
pub fn hevc(data: &[u8], framing: Framing) -> Option<HevcUnit> {
    let mut first_vcl = None;
    let (mut temporal_id, mut side_effects) = (0u8, false);
    for u in units(data, framing)? {
        if u.len() < 2 {
            return None;
        }
        let kind = (u[0] >> 1) & 0x3f;
        let layer = ((u[0] & 1) << 5) | (u[1] >> 3);
        let tid = (u[1] & 7).checked_sub(1)?;
        match kind {
            0..=31 if layer == 0 => {
                first_vcl.get_or_insert(kind);
                temporal_id = temporal_id.max(tid);
            }
            35 | 38 | 39 | 40 if layer == 0 => {}
            _ => side_effects = true,
        }
    }
    Some(HevcUnit {
        nal_type: first_vcl?,
        temporal_id,
        side_effects,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn length_prefixed(units: &[&[u8]]) -> Vec<u8> {
        let mut v = Vec::new();
        for u in units {
            v.extend_from_slice(&(u.len() as u32).to_be_bytes());
            v.extend_from_slice(u);
        }
        v
    }

    #[test]
    fn h264_headers_in_both_framings() {
        // SEI, then a non-reference slice (nal_ref_idc 0, type 1).
        let nonref = length_prefixed(&[&[0x06, 0x05, 0x01], &[0x01, 0x88]]);
        let u = h264(&nonref, Framing::Length(4)).unwrap();
        assert_eq!(
            u,
            H264Unit {
                idr: false,
                reference: false,
                side_effects: false
            }
        );
        // SPS (7), PPS (8), IDR slice with nal_ref_idc 3, as Annex B.
        let idr = [
            0, 0, 0, 1, 0x67, 0x42, 0, 0, 1, 0x68, 0xce, 0, 0, 1, 0x65, 0x88, 0x84,
        ];
        let u = h264(&idr, Framing::AnnexB).unwrap();
        assert!(u.idr && u.reference && u.side_effects, "{u:?}");
        // A length running past the packet, and a packet without slices.
        assert_eq!(h264(&[0, 0, 0, 9, 0x65], Framing::Length(4)), None);
        assert_eq!(
            h264(&length_prefixed(&[&[0x09, 0x10]]), Framing::Length(4)),
            None
        );
    }

    #[test]
    fn hevc_headers() {
        // TRAIL_N (0) at TemporalId 0, after an access unit delimiter (35).
        let p = length_prefixed(&[&[35 << 1, 1, 0x50], &[0, 1, 0xaf]]);
        let u = hevc(&p, Framing::Length(4)).unwrap();
        assert_eq!(u.nal_type, 0);
        assert!(u.sub_layer_non_reference() && !u.side_effects && u.temporal_id == 0);
        // CRA (21) with a VPS (32) before it; RASL_N (8) at TemporalId 2.
        let cra = length_prefixed(&[&[32 << 1, 1, 0], &[21 << 1, 1, 0]]);
        let u = hevc(&cra, Framing::Length(4)).unwrap();
        assert!(u.irap() && !u.bla() && u.side_effects);
        let rasl = hevc(&length_prefixed(&[&[8 << 1, 3, 0]]), Framing::Length(4)).unwrap();
        assert!(rasl.rasl() && rasl.sub_layer_non_reference() && rasl.temporal_id == 2);
        // A slice of layer 1 beside the base layer's TRAIL_R: a side effect, not droppable.
        let two = length_prefixed(&[&[1 << 1, 1, 0], &[1 << 1, (1 << 3) | 1, 0]]);
        assert!(hevc(&two, Framing::Length(4)).unwrap().side_effects);
    }

    #[test]
    fn framing_from_extradata() {
        assert_eq!(Framing::of(false, &[]), Framing::AnnexB);
        assert_eq!(Framing::of(false, &[0, 0, 0, 1, 0x67]), Framing::AnnexB);
        assert_eq!(
            Framing::of(false, &[1, 0x64, 0, 0x1f, 0xff, 0xe1]),
            Framing::Length(4)
        );
        let mut hvcc = vec![1u8; 23];
        hvcc[21] = 0x0f;
        assert_eq!(Framing::of(true, &hvcc), Framing::Length(4));
    }
}
