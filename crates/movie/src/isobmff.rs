//! A fast-start MP4 (ISO/IEC 14496-12/-14/-15) written without holding the movie in memory:
//! encoded samples go to a spool file as they arrive (only their sizes and offsets are kept),
//! and at the end the file is written as `ftyp`, `moov`, then `mdat` copied from the spool. The
//! spool is unlinked as soon as it is opened, so nothing of it outlives the process.
//!
//! One H.264 track (AVC, 4-byte lengths) and one AAC-LC track, one sample per chunk, 64-bit
//! chunk offsets.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Video timescale: 90 kHz divides every frame rate we use.
const VIDEO_TIMESCALE: u32 = 90_000;
/// Movie timescale (mvhd, tkhd): milliseconds.
const MOVIE_TIMESCALE: u32 = 1000;

#[derive(Default)]
struct Track {
    sizes: Vec<u32>,
    offsets: Vec<u64>,
    sync: Vec<u32>,
}

/// The streaming muxer.
pub(crate) struct Mux<W: Write> {
    out: W,
    spool: File,
    spool_len: u64,
    video: Track,
    audio: Track,
    sps: Vec<u8>,
    pps: Vec<u8>,
    width: u16,
    height: u16,
    fps: u32,
    rate: u32,
    avcc: Vec<u8>,
}

/// Split an Annex-B stream into NAL units (start codes of 3 or 4 bytes).
fn nal_units(b: &[u8]) -> impl Iterator<Item = &[u8]> {
    let mut starts = Vec::new();
    let mut i = 0;
    while i + 3 <= b.len() {
        if b[i] == 0 && b[i + 1] == 0 && b[i + 2] == 1 {
            starts.push(i + 3);
            i += 3;
        } else {
            i += 1;
        }
    }
    let ends: Vec<usize> = starts
        .iter()
        .skip(1)
        .map(|&s| {
            let mut e = s - 3;
            // A 4-byte start code's leading zero belongs to it, not to the NAL before.
            while e > 0 && b[e - 1] == 0 {
                e -= 1;
            }
            e
        })
        .chain(std::iter::once(b.len()))
        .collect();
    starts
        .into_iter()
        .zip(ends)
        .map(move |(s, e)| &b[s..e.max(s)])
        .filter(|n| !n.is_empty())
}

impl<W: Write> Mux<W> {
    /// A muxer writing to `out`, spooling in a file made (and at once unlinked) in `dir`.
    pub(crate) fn new(
        out: W,
        dir: &Path,
        width: usize,
        height: usize,
        fps: u32,
        rate: u32,
    ) -> std::io::Result<Self> {
        let path = dir.join(format!(
            ".mdat-{}-{:x}.spool",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0)
        ));
        let spool = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)?;
        std::fs::remove_file(&path)?;
        Ok(Self {
            out,
            spool,
            spool_len: 0,
            video: Track::default(),
            audio: Track::default(),
            sps: Vec::new(),
            pps: Vec::new(),
            width: width as u16,
            height: height as u16,
            fps,
            rate,
            avcc: Vec::new(),
        })
    }

    /// One encoded frame (Annex-B). Parameter sets are kept for `avcC`, the rest goes in.
    pub(crate) fn write_video(&mut self, annexb: &[u8], key: bool) -> std::io::Result<()> {
        self.avcc.clear();
        for nal in nal_units(annexb) {
            match nal[0] & 0x1f {
                7 if self.sps.is_empty() => self.sps = nal.to_vec(),
                8 if self.pps.is_empty() => self.pps = nal.to_vec(),
                // Parameter sets (kept above) and access unit delimiters stay out of samples.
                7..=9 => {}
                _ => {
                    self.avcc
                        .extend_from_slice(&(nal.len() as u32).to_be_bytes());
                    self.avcc.extend_from_slice(nal);
                }
            }
        }
        if self.avcc.is_empty() {
            // openh264 skipped the frame: an empty sample keeps the timing (never seen).
            return Ok(());
        }
        if key {
            self.video.sync.push(self.video.sizes.len() as u32 + 1);
        }
        let data = std::mem::take(&mut self.avcc);
        self.sample(true, &data)?;
        self.avcc = data;
        Ok(())
    }

    /// One AAC frame (with or without its ADTS header).
    pub(crate) fn write_audio(&mut self, frame: &[u8]) -> std::io::Result<()> {
        let raw = if frame.len() > 7 && frame[0] == 0xff && frame[1] & 0xf0 == 0xf0 {
            let hdr = if frame[1] & 1 == 0 { 9 } else { 7 };
            &frame[hdr.min(frame.len())..]
        } else {
            frame
        };
        self.sample(false, raw)
    }

    fn sample(&mut self, video: bool, data: &[u8]) -> std::io::Result<()> {
        self.spool.write_all(data)?;
        let t = if video {
            &mut self.video
        } else {
            &mut self.audio
        };
        t.offsets.push(self.spool_len);
        t.sizes.push(data.len() as u32);
        self.spool_len += data.len() as u64;
        Ok(())
    }

    /// Video frames so far.
    pub(crate) fn video_frames(&self) -> usize {
        self.video.sizes.len()
    }

    /// Write `ftyp`, `moov` and `mdat` (copied from the spool); returns the writer.
    pub(crate) fn finish(mut self) -> std::io::Result<W> {
        if self.sps.is_empty() || self.pps.is_empty() {
            return Err(std::io::Error::other(
                "no H.264 parameter sets in the stream",
            ));
        }
        let ftyp = ftyp();
        // The offsets depend on the moov's size, which does not depend on them (co64).
        let probe = self.moov(0);
        let mdat_header = 16u64;
        let base = ftyp.len() as u64 + probe.len() as u64 + mdat_header;
        let moov = self.moov(base);
        debug_assert_eq!(moov.len(), probe.len());
        self.out.write_all(&ftyp)?;
        self.out.write_all(&moov)?;
        // mdat with a 64-bit size.
        self.out.write_all(&1u32.to_be_bytes())?;
        self.out.write_all(b"mdat")?;
        self.out
            .write_all(&(mdat_header + self.spool_len).to_be_bytes())?;
        self.spool.seek(SeekFrom::Start(0))?;
        let copied = std::io::copy(&mut (&self.spool).take(self.spool_len), &mut self.out)?;
        if copied != self.spool_len {
            return Err(std::io::Error::other("the spool came back short"));
        }
        self.out.flush()?;
        Ok(self.out)
    }

    fn moov(&self, base: u64) -> Vec<u8> {
        let vdur = self.video.sizes.len() as u64 * (VIDEO_TIMESCALE / self.fps.max(1)) as u64;
        let adur = self.audio.sizes.len() as u64 * 1024;
        let ms = |d: u64, scale: u32| d * MOVIE_TIMESCALE as u64 / scale.max(1) as u64;
        let movie_ms = ms(vdur, VIDEO_TIMESCALE).max(ms(adur, self.rate));
        let mut body = mvhd(movie_ms);
        body.extend(self.video_trak(base, ms(vdur, VIDEO_TIMESCALE), vdur));
        if !self.audio.sizes.is_empty() {
            body.extend(self.audio_trak(base, ms(adur, self.rate), adur));
        }
        boxed(b"moov", &body)
    }

    fn video_trak(&self, base: u64, movie_dur: u64, media_dur: u64) -> Vec<u8> {
        let delta = VIDEO_TIMESCALE / self.fps.max(1);
        let mut avcc = vec![1, self.sps[1], self.sps[2], self.sps[3], 0xff, 0xe1];
        avcc.extend((self.sps.len() as u16).to_be_bytes());
        avcc.extend(&self.sps);
        avcc.push(1);
        avcc.extend((self.pps.len() as u16).to_be_bytes());
        avcc.extend(&self.pps);
        let mut avc1 = vec![0u8; 6];
        avc1.extend(1u16.to_be_bytes()); // data reference index
        avc1.extend([0u8; 16]);
        avc1.extend(self.width.to_be_bytes());
        avc1.extend(self.height.to_be_bytes());
        avc1.extend(0x0048_0000u32.to_be_bytes());
        avc1.extend(0x0048_0000u32.to_be_bytes());
        avc1.extend(0u32.to_be_bytes());
        avc1.extend(1u16.to_be_bytes()); // frames per sample
        avc1.extend([0u8; 32]); // compressor name
        avc1.extend(0x0018u16.to_be_bytes());
        avc1.extend((-1i16).to_be_bytes());
        avc1.extend(boxed(b"avcC", &avcc));
        let stsd = full(
            b"stsd",
            0,
            &[&1u32.to_be_bytes()[..], &boxed(b"avc1", &avc1)].concat(),
        );
        let mut stbl = stsd;
        stbl.extend(stts(self.video.sizes.len() as u32, delta));
        let mut stss = (self.video.sync.len() as u32).to_be_bytes().to_vec();
        for s in &self.video.sync {
            stss.extend(s.to_be_bytes());
        }
        stbl.extend(full(b"stss", 0, &stss));
        stbl.extend(stsc_stsz_co64(&self.video, base));
        let vmhd = full(b"vmhd", 1, &[0u8; 8]);
        let minf = [vmhd, dinf(), boxed(b"stbl", &stbl)].concat();
        let mdia = [
            mdhd(VIDEO_TIMESCALE, media_dur),
            hdlr(b"vide", "VideoHandler"),
            boxed(b"minf", &minf),
        ]
        .concat();
        let tkhd = tkhd(1, movie_dur, 0, self.width, self.height);
        boxed(b"trak", &[tkhd, boxed(b"mdia", &mdia)].concat())
    }

    fn audio_trak(&self, base: u64, movie_dur: u64, media_dur: u64) -> Vec<u8> {
        let index = [
            96000, 88200, 64000, 48000, 44100, 32000, 24000, 22050, 16000, 12000, 11025, 8000, 7350,
        ]
        .iter()
        .position(|&r| r == self.rate)
        .unwrap_or(4) as u8;
        // AudioSpecificConfig: AAC-LC (2), the rate's index, mono.
        let asc = [(2 << 3) | (index >> 1), ((index & 1) << 7) | (1 << 3)];
        let dsi = descr(5, &asc);
        let mut dcd = vec![0x40, 0x15, 0, 0, 0];
        dcd.extend(128_000u32.to_be_bytes());
        dcd.extend(0u32.to_be_bytes());
        dcd.extend(dsi);
        let mut es = vec![0, 1, 0];
        es.extend(descr(4, &dcd));
        es.extend(descr(6, &[2]));
        let esds = full(b"esds", 0, &descr(3, &es));
        let mut mp4a = vec![0u8; 6];
        mp4a.extend(1u16.to_be_bytes());
        mp4a.extend([0u8; 8]);
        mp4a.extend(1u16.to_be_bytes()); // channels
        mp4a.extend(16u16.to_be_bytes());
        mp4a.extend([0u8; 4]);
        mp4a.extend((self.rate.min(65_535) << 16).to_be_bytes());
        mp4a.extend(esds);
        let stsd = full(
            b"stsd",
            0,
            &[&1u32.to_be_bytes()[..], &boxed(b"mp4a", &mp4a)].concat(),
        );
        let mut stbl = stsd;
        stbl.extend(stts(self.audio.sizes.len() as u32, 1024));
        stbl.extend(stsc_stsz_co64(&self.audio, base));
        let smhd = full(b"smhd", 0, &[0u8; 4]);
        let minf = [smhd, dinf(), boxed(b"stbl", &stbl)].concat();
        let mdia = [
            mdhd(self.rate, media_dur),
            hdlr(b"soun", "SoundHandler"),
            boxed(b"minf", &minf),
        ]
        .concat();
        let tkhd = tkhd(2, movie_dur, 0x0100, 0, 0);
        boxed(b"trak", &[tkhd, boxed(b"mdia", &mdia)].concat())
    }
}

fn boxed(kind: &[u8; 4], body: &[u8]) -> Vec<u8> {
    let mut v = ((body.len() + 8) as u32).to_be_bytes().to_vec();
    v.extend_from_slice(kind);
    v.extend_from_slice(body);
    v
}

fn full(kind: &[u8; 4], flags: u32, body: &[u8]) -> Vec<u8> {
    let mut b = (flags & 0x00ff_ffff).to_be_bytes().to_vec();
    b.extend_from_slice(body);
    boxed(kind, &b)
}

/// An MPEG-4 descriptor with a 4-byte size (ISO/IEC 14496-1 §8.3.3).
fn descr(tag: u8, body: &[u8]) -> Vec<u8> {
    let n = body.len() as u32;
    let mut v = vec![
        tag,
        0x80 | ((n >> 21) & 0x7f) as u8,
        0x80 | ((n >> 14) & 0x7f) as u8,
        0x80 | ((n >> 7) & 0x7f) as u8,
        (n & 0x7f) as u8,
    ];
    v.extend_from_slice(body);
    v
}

const MATRIX: [u32; 9] = [0x0001_0000, 0, 0, 0, 0x0001_0000, 0, 0, 0, 0x4000_0000];

fn ftyp() -> Vec<u8> {
    let mut b = b"isom".to_vec();
    b.extend(0x200u32.to_be_bytes());
    for c in [b"isom", b"iso2", b"avc1", b"mp41"] {
        b.extend_from_slice(c);
    }
    boxed(b"ftyp", &b)
}

fn mvhd(duration_ms: u64) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend([0u8; 8]); // creation, modification
    b.extend(MOVIE_TIMESCALE.to_be_bytes());
    b.extend((duration_ms as u32).to_be_bytes());
    b.extend(0x0001_0000u32.to_be_bytes()); // rate 1.0
    b.extend(0x0100u16.to_be_bytes()); // volume 1.0
    b.extend([0u8; 10]);
    for m in MATRIX {
        b.extend(m.to_be_bytes());
    }
    b.extend([0u8; 24]);
    b.extend(3u32.to_be_bytes()); // next track id
    full(b"mvhd", 0, &b)
}

fn tkhd(id: u32, duration: u64, volume: u16, w: u16, h: u16) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend([0u8; 8]);
    b.extend(id.to_be_bytes());
    b.extend([0u8; 4]);
    b.extend((duration as u32).to_be_bytes());
    b.extend([0u8; 8]);
    b.extend([0u8; 4]); // layer, alternate group
    b.extend(volume.to_be_bytes());
    b.extend([0u8; 2]);
    for m in MATRIX {
        b.extend(m.to_be_bytes());
    }
    b.extend(((w as u32) << 16).to_be_bytes());
    b.extend(((h as u32) << 16).to_be_bytes());
    full(b"tkhd", 3, &b) // enabled, in movie
}

fn mdhd(timescale: u32, duration: u64) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend([0u8; 8]);
    b.extend(timescale.to_be_bytes());
    b.extend((duration as u32).to_be_bytes());
    b.extend(0x55c4u16.to_be_bytes()); // "und"
    b.extend([0u8; 2]);
    full(b"mdhd", 0, &b)
}

fn hdlr(kind: &[u8; 4], name: &str) -> Vec<u8> {
    let mut b = vec![0u8; 4];
    b.extend_from_slice(kind);
    b.extend([0u8; 12]);
    b.extend_from_slice(name.as_bytes());
    b.push(0);
    full(b"hdlr", 0, &b)
}

fn dinf() -> Vec<u8> {
    let url = full(b"url ", 1, &[]);
    let dref = full(b"dref", 0, &[&1u32.to_be_bytes()[..], &url].concat());
    boxed(b"dinf", &dref)
}

fn stts(count: u32, delta: u32) -> Vec<u8> {
    let mut b = 1u32.to_be_bytes().to_vec();
    b.extend(count.to_be_bytes());
    b.extend(delta.to_be_bytes());
    full(b"stts", 0, &b)
}

fn stsc_stsz_co64(t: &Track, base: u64) -> Vec<u8> {
    let mut stsc = 1u32.to_be_bytes().to_vec();
    for v in [1u32, 1, 1] {
        stsc.extend(v.to_be_bytes());
    }
    let mut stsz = 0u32.to_be_bytes().to_vec();
    stsz.extend((t.sizes.len() as u32).to_be_bytes());
    for s in &t.sizes {
        stsz.extend(s.to_be_bytes());
    }
    let mut co64 = (t.offsets.len() as u32).to_be_bytes().to_vec();
    for o in &t.offsets {
        co64.extend((base + o).to_be_bytes());
    }
    [
        full(b"stsc", 0, &stsc),
        full(b"stsz", 0, &stsz),
        full(b"co64", 0, &co64),
    ]
    .concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annex_b_splits_on_three_and_four_byte_start_codes() {
        let b = [
            0, 0, 0, 1, 0x67, 1, 2, 0, 0, 1, 0x68, 3, 0, 0, 0, 1, 0x65, 4, 5,
        ];
        let n: Vec<&[u8]> = nal_units(&b).collect();
        assert_eq!(
            n,
            vec![&[0x67, 1, 2][..], &[0x68, 3][..], &[0x65, 4, 5][..]]
        );
    }

    #[test]
    fn descriptors_carry_their_length() {
        assert_eq!(descr(5, &[1, 2]), vec![5, 0x80, 0x80, 0x80, 2, 1, 2]);
    }
}
