//! The sample tables (`stsz`/`stz2`, `stco`/`co64`, `stsc`, `stts`, `ctts`) into one sample
//! list, and the edit list into a presentation window.

use super::boxes::{bad, child, need, Cur};
use super::Sample;
use crate::VisionError;

/// Most samples in one track (60 s at 240 fps is 14,400; AAC at 96 kHz is 5,625).
const MAX_SAMPLES: usize = 200_000;

pub(super) fn sample_table(stbl: &[u8]) -> Result<Vec<Sample>, VisionError> {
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
    Ok((0..n)
        .map(|i| Sample {
            offset: offsets[i],
            size: sizes[i],
            dts: dts[i],
            cts: cts[i],
        })
        .collect())
}

/// The edit list as a window on the media timeline. Empty edits (a delay before the first
/// frame) are skipped; the first real edit gives the start (`media_time`) and its length
/// (movie timescale) the end, as ffmpeg applies them.
pub(super) fn edit_window(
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
