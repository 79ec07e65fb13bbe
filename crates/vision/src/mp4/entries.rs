//! A track's boxes: `mdhd`, `hdlr`, and the sample description (`stsd`) with what decoding
//! needs from it (`avcC`, `esds`, `colr`), codecs named for a person when they are not ours.

use super::boxes::{bad, child, fourcc, need, Cur};
use super::tables::{edit_window, sample_table};
use super::{AvcConfig, Codec, ColourBox, Track};
use crate::VisionError;

pub(super) fn parse_trak(trak: &[u8], movie_scale: u32) -> Result<Track, VisionError> {
    let mdia = need(trak, b"mdia", "trak")?;
    let mdhd = need(mdia, b"mdhd", "mdia")?;
    let mut c = Cur::new(mdhd, "mdhd");
    let v = c.u8()?;
    c.take(3)?;
    let timescale = if v == 1 {
        c.take(16)?;
        c.u32()?
    } else {
        c.take(8)?;
        c.u32()?
    };
    if timescale == 0 {
        return Err(bad("a track's timescale is 0"));
    }
    let hdlr = need(mdia, b"hdlr", "mdia")?;
    let mut c = Cur::new(hdlr, "hdlr");
    c.take(8)?;
    let h = c.take(4)?;
    let handler = [h[0], h[1], h[2], h[3]];
    let minf = need(mdia, b"minf", "mdia")?;
    let stbl = need(minf, b"stbl", "minf")?;
    let stsd = need(stbl, b"stsd", "stbl")?;
    let (codec, width, height, audio, colour) = parse_stsd(stsd)?;
    let samples = sample_table(stbl)?;
    let window = match child(trak, b"edts")?.and_then(|e| child(e, b"elst").ok().flatten()) {
        Some(elst) => edit_window(elst, timescale, movie_scale)?,
        None => (0, None),
    };
    Ok(Track {
        handler,
        timescale,
        codec,
        width,
        height,
        audio,
        colour,
        samples,
        window,
    })
}

pub(super) type StsdParts = (Codec, u32, u32, Option<(u32, u16)>, Option<ColourBox>);

pub(super) fn parse_stsd(stsd: &[u8]) -> Result<StsdParts, VisionError> {
    let mut c = Cur::new(stsd, "stsd");
    c.take(4)?;
    if c.u32()? == 0 {
        return Err(bad("a track has no sample description"));
    }
    let size = c.u32()? as usize;
    let k = c.take(4)?;
    let kind = [k[0], k[1], k[2], k[3]];
    if size < 8 {
        return Err(bad("a sample description has an impossible size"));
    }
    let entry = c.take(size - 8)?;
    let named = |n: &str| Codec::Other(n.to_string());
    match &kind {
        b"avc1" | b"avc3" | b"hvc1" | b"hev1" | b"av01" | b"vp09" | b"vp08" | b"mp4v" | b"s263"
        | b"mjpa" | b"jpeg" => {
            // VisualSampleEntry: 78 bytes, then child boxes.
            let mut e = Cur::new(entry, "visual sample entry");
            e.take(24)?;
            let width = e.u16()? as u32;
            let height = e.u16()? as u32;
            e.take(50)?;
            let boxes = e.rest();
            let colour = match child(boxes, b"colr")? {
                Some(b) => parse_colr(b)?,
                None => None,
            };
            let codec = match &kind {
                b"avc1" | b"avc3" => Codec::H264(parse_avcc(need(boxes, b"avcC", "avc1")?)?),
                b"hvc1" | b"hev1" => named("HEVC (H.265)"),
                b"av01" => named("AV1"),
                b"vp09" => named("VP9"),
                b"vp08" => named("VP8"),
                b"mp4v" => named("MPEG-4 Part 2 (DivX/Xvid)"),
                b"s263" => named("H.263"),
                _ => named("Motion JPEG"),
            };
            Ok((codec, width, height, None, colour))
        }
        b"mp4a" => {
            // AudioSampleEntry: 28 bytes (v0/v1), then esds (maybe inside QuickTime 'wave').
            let mut e = Cur::new(entry, "audio sample entry");
            e.take(8)?;
            let version = e.u16()?;
            e.take(6)?;
            let channels = e.u16()?;
            e.take(6)?;
            let rate = e.u32()? >> 16;
            let extra = match version {
                1 => 16,
                2 => 36,
                _ => 0,
            };
            e.take(extra)?;
            let boxes = e.rest();
            let esds = match child(boxes, b"esds")? {
                Some(b) => Some(b),
                None => child(boxes, b"wave")?.and_then(|w| child(w, b"esds").ok().flatten()),
            };
            let Some(esds) = esds else {
                return Err(bad("an AAC track has no esds box"));
            };
            let (object, asc) = parse_esds(esds)?;
            let codec = match object {
                0x40 | 0x66 | 0x67 | 0x68 => Codec::Aac(asc),
                0x69 | 0x6B => named("MP3"),
                o => Codec::Other(format!("MPEG-4 audio object type 0x{o:02x}")),
            };
            Ok((codec, 0, 0, Some((rate, channels)), None))
        }
        other => Ok((Codec::Other(fourcc(other)), 0, 0, None, None)),
    }
}

pub(super) fn parse_colr(b: &[u8]) -> Result<Option<ColourBox>, VisionError> {
    let mut c = Cur::new(b, "colr");
    let t = c.take(4)?;
    match t {
        b"nclx" | b"nclc" => {
            c.take(4)?;
            let matrix = c.u16()?;
            let full_range = if t == b"nclx" {
                c.u8()? & 0x80 != 0
            } else {
                false
            };
            Ok(Some(ColourBox { matrix, full_range }))
        }
        _ => Ok(None),
    }
}

pub(super) fn parse_avcc(b: &[u8]) -> Result<AvcConfig, VisionError> {
    let mut c = Cur::new(b, "avcC");
    c.take(4)?;
    let nal_length_size = (c.u8()? & 3) as usize + 1;
    if nal_length_size == 3 {
        return Err(bad("avcC: a NAL length of 3 bytes is not allowed"));
    }
    let mut sps = Vec::new();
    for _ in 0..(c.u8()? & 0x1f) {
        let n = c.u16()? as usize;
        sps.push(c.take(n)?.to_vec());
    }
    let mut pps = Vec::new();
    for _ in 0..c.u8()? {
        let n = c.u16()? as usize;
        pps.push(c.take(n)?.to_vec());
    }
    if sps.is_empty() || pps.is_empty() {
        return Err(bad("avcC holds no SPS or no PPS"));
    }
    Ok(AvcConfig {
        nal_length_size,
        sps,
        pps,
    })
}

/// ES_Descriptor → DecoderConfigDescriptor (object type) → DecoderSpecificInfo (the ASC).
pub(super) fn parse_esds(b: &[u8]) -> Result<(u8, Vec<u8>), VisionError> {
    let mut c = Cur::new(b, "esds");
    c.take(4)?;
    let desc = |c: &mut Cur| -> Result<(u8, usize), VisionError> {
        let tag = c.u8()?;
        let mut len = 0usize;
        for _ in 0..4 {
            let v = c.u8()?;
            len = (len << 7) | (v & 0x7f) as usize;
            if v & 0x80 == 0 {
                break;
            }
        }
        Ok((tag, len))
    };
    let (tag, _) = desc(&mut c)?;
    if tag != 0x03 {
        return Err(bad("esds: no ES descriptor"));
    }
    c.take(2)?;
    let flags = c.u8()?;
    if flags & 0x80 != 0 {
        c.take(2)?;
    }
    if flags & 0x40 != 0 {
        let n = c.u8()? as usize;
        c.take(n)?;
    }
    if flags & 0x20 != 0 {
        c.take(2)?;
    }
    let (tag, _) = desc(&mut c)?;
    if tag != 0x04 {
        return Err(bad("esds: no decoder configuration"));
    }
    let object = c.u8()?;
    c.take(12)?;
    let mut asc = Vec::new();
    if c.left() > 0 {
        let (tag, len) = desc(&mut c)?;
        if tag == 0x05 {
            asc = c.take(len)?.to_vec();
        }
    }
    Ok((object, asc))
}
