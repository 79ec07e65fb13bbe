//! Animated GIF with one global palette, unchanged pixels transparent, and each frame cropped
//! to the rectangle that changed: a face on a still background compresses well.

use crate::MovieError;
use std::io::Write;

/// Sum of |ΔR|+|ΔG|+|ΔB| (sRGB levels) below which a pixel counts as unchanged.
const KEEP: i32 = 15;

/// 4×4 Bayer thresholds: an ordered dither of ±4 levels before the palette lookup (whose
/// cache works on 32 levels per channel) turns the backdrop's gradient bands into a fine,
/// fixed pattern. Fixed per pixel, so a still background stays unchanged between frames.
const BAYER: [[i16; 4]; 4] = [[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]];

/// Palette index kept for "unchanged since the last frame".
const TRANSPARENT: u8 = 255;

/// Streams RGBA frames into a looping GIF.
pub struct GifWriter<W: Write> {
    // The encoder is created at the first frame: the global palette comes from it.
    out: Option<W>,
    enc: Option<gif::Encoder<W>>,
    width: usize,
    height: usize,
    delay_cs: u16,
    palette: Option<Palette>,
    prev: Vec<u8>,
}

struct Palette {
    quant: color_quant::NeuQuant,
    // 15-bit RGB → index cache (0xFFFF = not looked up yet).
    cache: Vec<u16>,
}

impl Palette {
    fn index(&mut self, r: u8, g: u8, b: u8) -> u8 {
        let key = ((r as usize >> 3) << 10) | ((g as usize >> 3) << 5) | (b as usize >> 3);
        let c = self.cache[key];
        if c != 0xFFFF {
            return c as u8;
        }
        let i = self.quant.index_of(&[r | 4, g | 4, b | 4, 255]) as u8;
        self.cache[key] = i as u16;
        i
    }
}

/// The pixels the palette is learned from: the whole frame once, and the middle half of it
/// (where the face is) four times more. Learned from the frame as it is, the backdrop's
/// gradient and the shirt took most of the 255 entries: Kwame's skin got 11, and his
/// forehead and cheeks turned olive in the GIF. The backdrop needs few, because it is dithered.
fn palette_sample(rgba: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(rgba.len() * 2);
    v.extend_from_slice(rgba);
    let (x0, x1, y0, y1) = (w / 4, w - w / 4, h / 8, h - h / 8);
    for _ in 0..4 {
        for y in y0..y1 {
            v.extend_from_slice(&rgba[(y * w + x0) * 4..(y * w + x1) * 4]);
        }
    }
    v
}

impl<W: Write> GifWriter<W> {
    /// Start a GIF; the palette is learned from the first frame (the face and background are
    /// all there).
    pub fn new(out: W, width: usize, height: usize, fps: u32) -> Result<Self, MovieError> {
        if width == 0 || height == 0 || width > 65535 || height > 65535 {
            return Err(MovieError::Gif(format!("bad size {width}x{height}")));
        }
        Ok(Self {
            out: Some(out),
            enc: None,
            width,
            height,
            delay_cs: (100 / fps.max(1)) as u16,
            palette: None,
            prev: Vec::new(),
        })
    }

    /// Add a frame (RGBA, the GIF's size).
    pub fn push(&mut self, rgba: &[u8]) -> Result<(), MovieError> {
        let (w, h) = (self.width, self.height);
        if rgba.len() != w * h * 4 {
            return Err(MovieError::FrameSize(rgba.len(), w * h * 4, w, h));
        }
        let first = self.enc.is_none();
        let pal = self.palette.get_or_insert_with(|| Palette {
            quant: color_quant::NeuQuant::new(10, 255, &palette_sample(rgba, w, h)),
            cache: vec![0xFFFF; 1 << 15],
        });
        let mut idx: Vec<u8> = rgba
            .chunks_exact(4)
            .enumerate()
            .map(|(i, p)| {
                let d = BAYER[(i / w) % 4][(i % w) % 4] / 2 - 4;
                let q = |v: u8| (v as i16 + d).clamp(0, 255) as u8;
                pal.index(q(p[0]), q(p[1]), q(p[2]))
            })
            .collect();
        if !first {
            // A pixel whose new colour is within a few levels of what is already shown keeps
            // it: lighting drift between frames would otherwise flip palette entries all over.
            let map = pal.quant.color_map_rgb();
            for (i, p) in rgba.chunks_exact(4).enumerate() {
                let shown = &map[self.prev[i] as usize * 3..self.prev[i] as usize * 3 + 3];
                let d: i32 = (0..3).map(|k| (p[k] as i32 - shown[k] as i32).abs()).sum();
                if d <= KEEP {
                    idx[i] = self.prev[i];
                }
            }
        }
        let (mut x0, mut y0, mut x1, mut y1) = (0, 0, w - 1, h - 1);
        if !first {
            // Crop to what changed; inside the crop, unchanged pixels are transparent.
            let (mut a, mut b, mut c, mut d) = (w, h, 0usize, 0usize);
            for y in 0..h {
                for x in 0..w {
                    if idx[y * w + x] != self.prev[y * w + x] {
                        a = a.min(x);
                        b = b.min(y);
                        c = c.max(x);
                        d = d.max(y);
                    }
                }
            }
            if a > c {
                // Nothing changed: a 1x1 transparent frame keeps the timing.
                (a, b, c, d) = (0, 0, 0, 0);
            }
            (x0, y0, x1, y1) = (a, b, c, d);
        }
        let cw = x1 - x0 + 1;
        let mut buf = Vec::with_capacity(cw * (y1 - y0 + 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * w + x;
                buf.push(if !first && idx[i] == self.prev[i] {
                    TRANSPARENT
                } else {
                    idx[i]
                });
            }
        }
        let g = |e: gif::EncodingError| MovieError::Gif(e.to_string());
        if let Some(out) = self.out.take() {
            let mut pal_rgb = pal.quant.color_map_rgb();
            pal_rgb.resize(256 * 3, 0);
            let mut enc = gif::Encoder::new(out, w as u16, h as u16, &pal_rgb).map_err(g)?;
            enc.set_repeat(gif::Repeat::Infinite).map_err(g)?;
            self.enc = Some(enc);
        }
        let f = gif::Frame {
            left: x0 as u16,
            top: y0 as u16,
            width: cw as u16,
            height: (y1 - y0 + 1) as u16,
            buffer: buf.into(),
            transparent: Some(TRANSPARENT),
            delay: self.delay_cs,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        if let Some(enc) = self.enc.as_mut() {
            enc.write_frame(&f).map_err(g)?;
        }
        std::mem::swap(&mut self.prev, &mut idx);
        Ok(())
    }

    /// Close the file.
    pub fn finish(self) -> Result<W, MovieError> {
        match self.enc {
            Some(enc) => enc.into_inner().map_err(|e| MovieError::Gif(e.to_string())),
            None => Err(MovieError::Gif("no frames".into())),
        }
    }
}
