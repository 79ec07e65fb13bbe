//! H.264 in MP4 to pictures: length-prefixed NAL units (AVCC) to Annex-B, the colour
//! description from the SPS when the file has no `colr` box, and openh264 decoding.

use crate::VisionError;

/// Append one MP4 sample's NAL units to `out` in Annex-B form (start codes). Zero-length NAL
/// units are skipped (some muxers write them); a length that runs past the sample is an error.
pub fn avcc_to_annexb(
    sample: &[u8],
    nal_length_size: usize,
    out: &mut Vec<u8>,
) -> Result<(), VisionError> {
    let mut p = 0usize;
    while p < sample.len() {
        if p + nal_length_size > sample.len() {
            return Err(VisionError::Malformed(
                "an H.264 sample ends inside a NAL length".into(),
            ));
        }
        let mut n = 0usize;
        for &b in &sample[p..p + nal_length_size] {
            n = (n << 8) | b as usize;
        }
        p += nal_length_size;
        if n == 0 {
            continue;
        }
        if p + n > sample.len() {
            return Err(VisionError::Malformed(format!(
                "an H.264 NAL unit of {n} bytes runs past its sample"
            )));
        }
        out.extend_from_slice(&[0, 0, 0, 1]);
        out.extend_from_slice(&sample[p..p + n]);
        p += n;
    }
    Ok(())
}

/// What the SPS says about the pictures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpsInfo {
    /// 1 = 4:2:0.
    pub chroma_format: u32,
    /// Luma bit depth.
    pub bit_depth: u32,
    /// VUI matrix_coefficients, if present.
    pub matrix: Option<u8>,
    /// VUI video_full_range_flag (false when absent).
    pub full_range: bool,
}

/// RBSP bit reader (emulation prevention bytes removed first).
struct Bits {
    b: Vec<u8>,
    p: usize,
}

impl Bits {
    fn new(nal: &[u8]) -> Self {
        let mut b = Vec::with_capacity(nal.len());
        let mut zeros = 0;
        for &x in nal {
            if zeros >= 2 && x == 3 {
                zeros = 0;
                continue;
            }
            zeros = if x == 0 { zeros + 1 } else { 0 };
            b.push(x);
        }
        Bits { b, p: 0 }
    }
    fn bit(&mut self) -> Result<u32, VisionError> {
        let byte = self
            .b
            .get(self.p / 8)
            .ok_or_else(|| VisionError::Malformed("the SPS is cut short".into()))?;
        let v = (byte >> (7 - self.p % 8)) & 1;
        self.p += 1;
        Ok(v as u32)
    }
    fn bits(&mut self, n: u32) -> Result<u32, VisionError> {
        let mut v = 0;
        for _ in 0..n {
            v = (v << 1) | self.bit()?;
        }
        Ok(v)
    }
    fn ue(&mut self) -> Result<u32, VisionError> {
        let mut zeros = 0;
        while self.bit()? == 0 {
            zeros += 1;
            if zeros > 31 {
                return Err(VisionError::Malformed(
                    "a bad Exp-Golomb code in the SPS".into(),
                ));
            }
        }
        Ok((1u32 << zeros) - 1 + self.bits(zeros)?)
    }
    fn se(&mut self) -> Result<i32, VisionError> {
        let k = self.ue()? as i64;
        Ok(if k % 2 == 1 { (k + 1) / 2 } else { -(k / 2) } as i32)
    }
}

/// Parse the parts of a sequence parameter set we need (H.264 7.3.2.1.1 and E.1.1).
pub fn parse_sps(nal: &[u8]) -> Result<SpsInfo, VisionError> {
    let mut r = Bits::new(nal);
    r.bits(8)?; // NAL header
    let profile = r.bits(8)? as u8;
    r.bits(16)?; // constraints, level
    r.ue()?; // sps id
    let (mut chroma_format, mut bit_depth) = (1, 8);
    if matches!(
        profile,
        100 | 110 | 122 | 244 | 44 | 83 | 86 | 118 | 128 | 138 | 139 | 134 | 135
    ) {
        chroma_format = r.ue()?;
        if chroma_format == 3 {
            r.bit()?;
        }
        bit_depth = r.ue()? + 8;
        r.ue()?;
        r.bit()?;
        if r.bit()? == 1 {
            for i in 0..(if chroma_format == 3 { 12 } else { 8 }) {
                if r.bit()? == 1 {
                    let size = if i < 6 { 16 } else { 64 };
                    let (mut last, mut next) = (8i32, 8i32);
                    for _ in 0..size {
                        if next != 0 {
                            next = (last + r.se()? + 256) % 256;
                        }
                        last = if next == 0 { last } else { next };
                    }
                }
            }
        }
    }
    r.ue()?; // log2_max_frame_num
    match r.ue()? {
        0 => {
            r.ue()?;
        }
        1 => {
            r.bit()?;
            r.se()?;
            r.se()?;
            for _ in 0..r.ue()?.min(255) {
                r.se()?;
            }
        }
        _ => {}
    }
    r.ue()?; // max_num_ref_frames
    r.bit()?;
    r.ue()?;
    r.ue()?;
    if r.bit()? == 0 {
        r.bit()?;
    }
    r.bit()?;
    if r.bit()? == 1 {
        for _ in 0..4 {
            r.ue()?;
        }
    }
    let (mut matrix, mut full_range) = (None, false);
    if r.bit()? == 1 {
        if r.bit()? == 1 && r.bits(8)? == 255 {
            r.bits(32)?;
        }
        if r.bit()? == 1 {
            r.bit()?;
        }
        if r.bit()? == 1 {
            r.bits(3)?;
            full_range = r.bit()? == 1;
            if r.bit()? == 1 {
                r.bits(16)?;
                matrix = Some(r.bits(8)? as u8);
            }
        }
    }
    Ok(SpsInfo {
        chroma_format,
        bit_depth,
        matrix,
        full_range,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn avcc_becomes_annexb_and_zero_length_units_are_dropped() {
        let sample = [0, 0, 0, 2, 0x65, 0xAA, 0, 0, 0, 0, 0, 0, 0, 1, 0x41];
        let mut out = Vec::new();
        avcc_to_annexb(&sample, 4, &mut out).unwrap();
        assert_eq!(out, [0, 0, 0, 1, 0x65, 0xAA, 0, 0, 0, 1, 0x41]);
    }

    #[test]
    fn a_nal_length_past_the_sample_is_an_error() {
        let mut out = Vec::new();
        assert!(avcc_to_annexb(&[0, 0, 0, 9, 0x65], 4, &mut out).is_err());
        assert!(avcc_to_annexb(&[0, 0], 4, &mut out).is_err());
    }

    #[test]
    fn exp_golomb_codes_decode() {
        // 1 → 0, 010 → 1, 011 → 2, 00100 → 3; se: 010 → +1, 011 → −1.
        let mut b = Bits {
            b: vec![0b1010_0110, 0b0100_0000],
            p: 0,
        };
        assert_eq!(b.ue().unwrap(), 0);
        assert_eq!(b.ue().unwrap(), 1);
        assert_eq!(b.ue().unwrap(), 2);
        assert_eq!(b.ue().unwrap(), 3);
        let mut b = Bits {
            b: vec![0b0100_1100],
            p: 0,
        };
        assert_eq!(b.se().unwrap(), 1);
        assert_eq!(b.se().unwrap(), -1);
    }
}
