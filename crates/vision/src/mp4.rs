//! An MP4 (ISO BMFF) demuxer that reads only what it needs: the `moov` box whole (capped), then
//! each sample by seeking. Our own, beside our own writer (`movie::isobmff`): the crates we
//! looked at either read the whole file into memory or ignore the edit list, and both matter
//! here (memory bounded by a few frames; frame k must be ffmpeg's frame k).

use crate::VisionError;
use std::io::{Read, Seek, SeekFrom};

/// Largest `moov` we read (a 60 s clip's tables are well under 1 MB).
const MAX_MOOV: u64 = 32 << 20;
/// Most samples in one track (60 s at 240 fps is 14,400; AAC at 96 kHz is 5,625).
const MAX_SAMPLES: usize = 200_000;

/// What codec a track carries, as named to a person.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Codec {
    /// H.264 with its `avcC` record.
    H264(AvcConfig),
    /// AAC with its AudioSpecificConfig.
    Aac(Vec<u8>),
    /// Anything else, by name (`HEVC`, `AV1`, `MPEG-4 Part 2`…).
    Other(String),
}

/// The decoder configuration of an H.264 track (ISO 14496-15 `avcC`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AvcConfig {
    /// Bytes of each NAL length prefix (1, 2 or 4).
    pub nal_length_size: usize,
    /// Sequence parameter sets.
    pub sps: Vec<Vec<u8>>,
    /// Picture parameter sets.
    pub pps: Vec<Vec<u8>>,
}

/// Colour description from a `colr` box (ITU-T H.273 code points).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColourBox {
    /// matrix_coefficients (1 = BT.709, 5/6 = BT.601, 9 = BT.2020).
    pub matrix: u16,
    /// Full (0–255) or limited (16–235) range; QuickTime's `nclc` has no flag (limited).
    pub full_range: bool,
}

/// One sample: where it is and when.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    /// File offset.
    pub offset: u64,
    /// Bytes.
    pub size: u32,
    /// Decode time (media timescale).
    pub dts: i64,
    /// Composition (presentation) time before the edit list (media timescale).
    pub cts: i64,
    /// A sync sample (IDR).
    pub sync: bool,
}

/// A track's samples and what is needed to present them.
#[derive(Debug, Clone)]
pub struct Track {
    /// `tkhd`/`mdhd` track id order, from 0.
    pub index: usize,
    /// `vide`, `soun`, …
    pub handler: [u8; 4],
    /// Media timescale (ticks per second).
    pub timescale: u32,
    /// What the samples are.
    pub codec: Codec,
    /// Pixel size (video).
    pub width: u32,
    /// Pixel size (video).
    pub height: u32,
    /// Audio rate (Hz) and channels.
    pub audio: Option<(u32, u16)>,
    /// Colour description, if the file gives one.
    pub colour: Option<ColourBox>,
    /// Samples in decode order.
    pub samples: Vec<Sample>,
    /// The presentation window in media ticks, from the edit list: [start, end).
    pub window: (i64, Option<i64>),
}

impl Track {
    /// Presentation times (seconds, edit list applied) of the samples that are shown, sorted;
    /// samples outside the edit window are decoded but not shown, as ffmpeg does.
    pub fn shown_times(&self) -> Vec<i64> {
        let mut cts: Vec<i64> = self
            .samples
            .iter()
            .map(|s| s.cts)
            .filter(|&c| self.in_window(c))
            .collect();
        cts.sort_unstable();
        cts
    }

    /// Whether a composition time is inside the edit window.
    pub fn in_window(&self, cts: i64) -> bool {
        cts >= self.window.0 && self.window.1.is_none_or(|e| cts < e)
    }

    /// Seconds of presentation.
    pub fn duration(&self) -> f64 {
        let shown = self.shown_times();
        match (shown.first(), shown.last()) {
            (Some(a), Some(b)) => {
                let step = self.samples.last().map_or(0, |s| {
                    let n = self.samples.len() as i64;
                    if n > 1 {
                        (s.dts - self.samples[0].dts) / (n - 1)
                    } else {
                        0
                    }
                });
                (b - a + step) as f64 / self.timescale.max(1) as f64
            }
            _ => 0.0,
        }
    }
}

/// The parsed movie: its tracks and the file length.
#[derive(Debug, Clone)]
pub struct Movie {
    /// Tracks in file order.
    pub tracks: Vec<Track>,
    /// File length in bytes.
    pub len: u64,
}

impl Movie {
    /// Parse the box structure and sample tables; every sample is checked to lie inside the
    /// file, so a truncated file is refused here, before anything is decoded.
    pub fn read<R: Read + Seek>(r: &mut R) -> Result<Movie, VisionError> {
        let len = r.seek(SeekFrom::End(0))?;
        r.seek(SeekFrom::Start(0))?;
        let mut pos = 0u64;
        let mut moov = None;
        let mut first = true;
        while pos + 8 <= len {
            r.seek(SeekFrom::Start(pos))?;
            let mut h = [0u8; 8];
            r.read_exact(&mut h)?;
            let mut size = u32::from_be_bytes([h[0], h[1], h[2], h[3]]) as u64;
            let kind = [h[4], h[5], h[6], h[7]];
            let mut header = 8;
            if size == 1 {
                let mut l = [0u8; 8];
                r.read_exact(&mut l)?;
                size = u64::from_be_bytes(l);
                header = 16;
            } else if size == 0 {
                size = len - pos;
            }
            if first {
                const TOP: [&[u8; 4]; 8] = [
                    b"ftyp", b"moov", b"mdat", b"free", b"skip", b"wide", b"uuid", b"pdin",
                ];
                if !TOP.contains(&&kind) {
                    return Err(VisionError::NotMp4(
                        "it does not start with an MP4 box (ftyp/moov/mdat)".into(),
                    ));
                }
                first = false;
            }
            if size < header {
                return Err(VisionError::NotMp4(format!(
                    "box '{}' at byte {pos} has an impossible size {size}",
                    fourcc(&kind)
                )));
            }
            if &kind == b"moov" {
                let body = size - header;
                if body > MAX_MOOV {
                    return Err(VisionError::Malformed(format!(
                        "the movie header is {body} bytes, more than {MAX_MOOV}"
                    )));
                }
                if pos + size > len {
                    return Err(VisionError::Truncated(
                        "the file ends inside its movie header (moov)".into(),
                    ));
                }
                let mut buf = vec![0u8; body as usize];
                r.read_exact(&mut buf)?;
                moov = Some(buf);
            } else if &kind == b"moof" {
                return Err(VisionError::Unsupported(
                    "fragmented MP4 (moof); re-mux it with `ffmpeg -i IN -c copy -movflags +faststart OUT.mp4`"
                        .into(),
                ));
            }
            pos = pos.saturating_add(size);
        }
        if first {
            return Err(VisionError::NotMp4("the file is empty or too short".into()));
        }
        let Some(moov) = moov else {
            return Err(VisionError::Truncated(
                "no movie header (moov): the file is truncated or not finished recording".into(),
            ));
        };
        let mvhd = need(&moov, b"mvhd", "moov")?;
        let mut c = Cur::new(mvhd, "mvhd");
        let v = c.u8()?;
        c.take(if v == 1 { 19 } else { 11 })?;
        let movie_scale = c.u32()?;
        let mut tracks = Vec::new();
        for (kind, body) in children(&moov)? {
            if &kind == b"trak" {
                tracks.push(parse_trak(body, tracks.len(), movie_scale)?);
            }
        }
        for t in &tracks {
            for s in &t.samples {
                if s.offset + s.size as u64 > len {
                    return Err(VisionError::Truncated(format!(
                        "the file is cut short: a sample at byte {} needs {} bytes, the file has {len}",
                        s.offset, s.size
                    )));
                }
            }
        }
        Ok(Movie { tracks, len })
    }

    /// The first video track.
    pub fn video(&self) -> Option<&Track> {
        self.tracks.iter().find(|t| &t.handler == b"vide")
    }

    /// The first audio track.
    pub fn audio(&self) -> Option<&Track> {
        self.tracks.iter().find(|t| &t.handler == b"soun")
    }
}

/// Read one sample's bytes.
pub fn read_sample<R: Read + Seek>(
    r: &mut R,
    s: &Sample,
    buf: &mut Vec<u8>,
) -> Result<(), VisionError> {
    r.seek(SeekFrom::Start(s.offset))?;
    buf.resize(s.size as usize, 0);
    r.read_exact(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            VisionError::Truncated(format!("the sample at byte {} is cut short", s.offset))
        } else {
            VisionError::Io(e)
        }
    })
}

fn fourcc(k: &[u8; 4]) -> String {
    k.iter()
        .map(|&b| if b.is_ascii_graphic() { b as char } else { '?' })
        .collect()
}

fn bad(what: &str) -> VisionError {
    VisionError::Malformed(what.to_string())
}

/// A bounds-checked big-endian cursor.
struct Cur<'a> {
    b: &'a [u8],
    p: usize,
    what: &'static str,
}

impl<'a> Cur<'a> {
    fn new(b: &'a [u8], what: &'static str) -> Self {
        Cur { b, p: 0, what }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], VisionError> {
        let end = self.p.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(VisionError::Malformed(format!(
                "the '{}' box is shorter than its contents say",
                self.what
            )));
        };
        let s = &self.b[self.p..end];
        self.p = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, VisionError> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, VisionError> {
        let s = self.take(2)?;
        Ok(u16::from_be_bytes([s[0], s[1]]))
    }
    fn u32(&mut self) -> Result<u32, VisionError> {
        let s = self.take(4)?;
        Ok(u32::from_be_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self) -> Result<u64, VisionError> {
        let s = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(u64::from_be_bytes(a))
    }
    fn left(&self) -> usize {
        self.b.len() - self.p
    }
    /// A table of `n` entries of `size` bytes must fit in what is left: no allocation
    /// larger than the box itself.
    fn count(&mut self, size: usize) -> Result<usize, VisionError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(size) > self.left() {
            return Err(VisionError::Malformed(format!(
                "the '{}' box claims {n} entries it does not hold",
                self.what
            )));
        }
        Ok(n)
    }
}

/// The child boxes of a container body.
type Boxes<'a> = Vec<([u8; 4], &'a [u8])>;

fn children(body: &[u8]) -> Result<Boxes<'_>, VisionError> {
    let mut out = Vec::new();
    let mut p = 0usize;
    while p + 8 <= body.len() {
        let size = u32::from_be_bytes([body[p], body[p + 1], body[p + 2], body[p + 3]]) as u64;
        let kind = [body[p + 4], body[p + 5], body[p + 6], body[p + 7]];
        let (size, header) = match size {
            1 => {
                if p + 16 > body.len() {
                    return Err(bad("a box header is cut short"));
                }
                let mut a = [0u8; 8];
                a.copy_from_slice(&body[p + 8..p + 16]);
                (u64::from_be_bytes(a), 16)
            }
            0 => ((body.len() - p) as u64, 8),
            s => (s, 8),
        };
        if size < header as u64 || p as u64 + size > body.len() as u64 {
            return Err(VisionError::Malformed(format!(
                "box '{}' is larger than the box that holds it",
                fourcc(&kind)
            )));
        }
        out.push((kind, &body[p + header..p + size as usize]));
        p += size as usize;
    }
    Ok(out)
}

fn child<'a>(body: &'a [u8], kind: &[u8; 4]) -> Result<Option<&'a [u8]>, VisionError> {
    Ok(children(body)?
        .into_iter()
        .find(|(k, _)| k == kind)
        .map(|(_, b)| b))
}

fn need<'a>(body: &'a [u8], kind: &[u8; 4], within: &str) -> Result<&'a [u8], VisionError> {
    child(body, kind)?
        .ok_or_else(|| VisionError::Malformed(format!("'{within}' has no '{}' box", fourcc(kind))))
}

fn parse_trak(trak: &[u8], index: usize, movie_scale: u32) -> Result<Track, VisionError> {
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
        index,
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

type StsdParts = (Codec, u32, u32, Option<(u32, u16)>, Option<ColourBox>);

fn parse_stsd(stsd: &[u8]) -> Result<StsdParts, VisionError> {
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
            let boxes = &entry[e.p..];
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
            let boxes = &entry[e.p..];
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

fn parse_colr(b: &[u8]) -> Result<Option<ColourBox>, VisionError> {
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

fn parse_avcc(b: &[u8]) -> Result<AvcConfig, VisionError> {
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
fn parse_esds(b: &[u8]) -> Result<(u8, Vec<u8>), VisionError> {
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

fn sample_table(stbl: &[u8]) -> Result<Vec<Sample>, VisionError> {
    // Sizes.
    let sizes: Vec<u32> = if let Some(b) = child(stbl, b"stsz")? {
        let mut c = Cur::new(b, "stsz");
        c.take(4)?;
        let fixed = c.u32()?;
        if fixed != 0 {
            let n = c.u32()? as usize;
            if n > MAX_SAMPLES {
                return Err(bad("more samples than a 60-second clip can have"));
            }
            vec![fixed; n]
        } else {
            let n = c.count(4)?;
            (0..n).map(|_| c.u32()).collect::<Result<_, _>>()?
        }
    } else if let Some(b) = child(stbl, b"stz2")? {
        let mut c = Cur::new(b, "stz2");
        c.take(7)?;
        let field = c.u8()?;
        let n = c.u32()? as usize;
        let bytes = match field {
            4 => n.div_ceil(2),
            8 => n,
            16 => n * 2,
            _ => return Err(bad("stz2: a field size other than 4, 8 or 16")),
        };
        let raw = c.take(bytes)?;
        (0..n)
            .map(|i| match field {
                4 => ((raw[i / 2] >> (if i % 2 == 0 { 4 } else { 0 })) & 15) as u32,
                8 => raw[i] as u32,
                _ => u16::from_be_bytes([raw[2 * i], raw[2 * i + 1]]) as u32,
            })
            .collect()
    } else {
        return Err(bad("a track has no sample sizes (stsz)"));
    };
    let n = sizes.len();
    if n > MAX_SAMPLES {
        return Err(bad("more samples than a 60-second clip can have"));
    }
    // Chunk offsets.
    let chunks: Vec<u64> = if let Some(b) = child(stbl, b"stco")? {
        let mut c = Cur::new(b, "stco");
        c.take(4)?;
        let k = c.count(4)?;
        (0..k)
            .map(|_| c.u32().map(|v| v as u64))
            .collect::<Result<_, _>>()?
    } else if let Some(b) = child(stbl, b"co64")? {
        let mut c = Cur::new(b, "co64");
        c.take(4)?;
        let k = c.count(8)?;
        (0..k).map(|_| c.u64()).collect::<Result<_, _>>()?
    } else {
        return Err(bad("a track has no chunk offsets (stco)"));
    };
    // Samples per chunk.
    let stsc = need(stbl, b"stsc", "stbl")?;
    let mut c = Cur::new(stsc, "stsc");
    c.take(4)?;
    let k = c.count(12)?;
    let mut runs = Vec::with_capacity(k);
    for _ in 0..k {
        let first = c.u32()? as usize;
        let per = c.u32()? as usize;
        c.u32()?;
        if first == 0 {
            return Err(bad("stsc: chunk numbers start at 1"));
        }
        runs.push((first - 1, per));
    }
    let mut offsets = Vec::with_capacity(n);
    'chunks: for (ci, &base) in chunks.iter().enumerate() {
        let per = runs
            .iter()
            .rev()
            .find(|(first, _)| *first <= ci)
            .map_or(0, |r| r.1);
        let mut off = base;
        for _ in 0..per {
            if offsets.len() == n {
                break 'chunks;
            }
            offsets.push(off);
            off += sizes[offsets.len() - 1] as u64;
        }
    }
    if offsets.len() != n {
        return Err(VisionError::Malformed(format!(
            "the chunk table places {} of {n} samples",
            offsets.len()
        )));
    }
    // Decode times.
    let stts = need(stbl, b"stts", "stbl")?;
    let mut c = Cur::new(stts, "stts");
    c.take(4)?;
    let k = c.count(8)?;
    let mut dts = Vec::with_capacity(n);
    let mut t = 0i64;
    for _ in 0..k {
        let count = c.u32()? as usize;
        let delta = c.u32()? as i64;
        for _ in 0..count.min(n - dts.len()) {
            dts.push(t);
            t += delta;
        }
    }
    while dts.len() < n {
        dts.push(t);
    }
    // Composition offsets (signed in version 1; version 0 read as signed too, as ffmpeg does).
    let mut cts: Vec<i64> = dts.clone();
    if let Some(b) = child(stbl, b"ctts")? {
        let mut c = Cur::new(b, "ctts");
        c.take(4)?;
        let k = c.count(8)?;
        let mut i = 0;
        for _ in 0..k {
            let count = c.u32()? as usize;
            let off = c.u32()? as i32 as i64;
            for _ in 0..count {
                if i < n {
                    cts[i] += off;
                    i += 1;
                }
            }
        }
    }
    // Sync samples (all are sync without stss).
    let mut sync = vec![true; n];
    if let Some(b) = child(stbl, b"stss")? {
        let mut c = Cur::new(b, "stss");
        c.take(4)?;
        let k = c.count(4)?;
        sync = vec![false; n];
        for _ in 0..k {
            let i = c.u32()? as usize;
            if (1..=n).contains(&i) {
                sync[i - 1] = true;
            }
        }
    }
    Ok((0..n)
        .map(|i| Sample {
            offset: offsets[i],
            size: sizes[i],
            dts: dts[i],
            cts: cts[i],
            sync: sync[i],
        })
        .collect())
}

/// The edit list as a window on the media timeline. Empty edits (a delay before the first
/// frame) are skipped; the first real edit gives the start (`media_time`) and its length
/// (movie timescale) the end, as ffmpeg applies them.
fn edit_window(
    elst: &[u8],
    media_scale: u32,
    movie_scale: u32,
) -> Result<(i64, Option<i64>), VisionError> {
    let mut c = Cur::new(elst, "elst");
    let v = c.u8()?;
    c.take(3)?;
    let k = c.count(if v == 1 { 20 } else { 12 })?;
    for _ in 0..k {
        let (dur, media_time) = if v == 1 {
            (c.u64()?, c.u64()? as i64)
        } else {
            (c.u32()? as u64, c.u32()? as i32 as i64)
        };
        c.u32()?;
        if media_time < 0 {
            continue;
        }
        let end = (dur > 0 && movie_scale > 0)
            .then(|| media_time + (dur as u128 * media_scale as u128 / movie_scale as u128) as i64);
        return Ok((media_time, end));
    }
    Ok((0, None))
}
