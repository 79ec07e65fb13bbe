//! PNG files for frames, written atomically (see [`crate::atomic`]).

use anyhow::Context;
use raster::Frame;
use std::path::Path;

/// Encode a frame as RGBA PNG bytes.
pub fn encode(frame: &Frame) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, frame.width as u32, frame.height as u32);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header()?;
        w.write_image_data(&frame.rgba)?;
    }
    Ok(out)
}

/// Write a PNG atomically so a half-written file never appears under the name.
pub fn write(frame: &Frame, path: &Path) -> anyhow::Result<()> {
    let bytes = encode(frame)?;
    crate::atomic::write(path, &bytes)
}

/// Read a PNG as an RGBA8 frame.
pub fn read(path: &Path) -> anyhow::Result<Frame> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    from_reader(std::io::BufReader::new(f))
}

/// Decode PNG bytes (RGBA or grey + alpha).
pub fn decode(bytes: &[u8]) -> anyhow::Result<Frame> {
    from_reader(std::io::Cursor::new(bytes))
}

fn from_reader<R: std::io::BufRead + std::io::Seek>(r: R) -> anyhow::Result<Frame> {
    let mut dec = png::Decoder::new(r);
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::ALPHA);
    let mut r = dec.read_info()?;
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf)?;
    let (w, h) = (info.width as usize, info.height as usize);
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf[..w * h * 4].to_vec(),
        png::ColorType::GrayscaleAlpha => buf[..w * h * 2]
            .chunks_exact(2)
            .flat_map(|p| [p[0], p[0], p[0], p[1]])
            .collect(),
        other => anyhow::bail!("unsupported PNG colour type {other:?}"),
    };
    Ok(Frame {
        width: w,
        height: h,
        rgba,
    })
}
