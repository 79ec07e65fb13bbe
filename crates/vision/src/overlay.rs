//! Drawing what the analysis saw on the frame: the face box, the lip map's region, the
//! fitted contour, the markers, and the lip map itself as an inset.

use crate::lipfit::contour;
use crate::lipmap::LipMap;
use crate::track::Observation;

/// An RGBA picture to draw on.
pub struct Canvas<'a> {
    /// Pixels, RGBA.
    pub px: &'a mut [u8],
    /// Width.
    pub w: usize,
    /// Height.
    pub h: usize,
}

impl Canvas<'_> {
    /// One pixel.
    pub fn dot(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let o = (y as usize * self.w + x as usize) * 4;
            self.px[o..o + 3].copy_from_slice(&c);
        }
    }

    /// A line, `thick` pixels wide.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3], thick: i64) {
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            for dy in 0..thick {
                for dx in 0..thick {
                    self.dot(
                        x.round() as i64 + dx - thick / 2,
                        y.round() as i64 + dy - thick / 2,
                        c,
                    );
                }
            }
        }
    }

    /// A rectangle outline.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, c: [u8; 3]) {
        self.line((x, y), (x + w, y), c, 1);
        self.line((x + w, y), (x + w, y + h), c, 1);
        self.line((x + w, y + h), (x, y + h), c, 1);
        self.line((x, y + h), (x, y), c, 1);
    }

    /// A cross (a marker's position).
    pub fn cross(&mut self, (x, y): (f64, f64), r: f64, c: [u8; 3]) {
        self.line((x - r, y), (x + r, y), c, 1);
        self.line((x, y - r), (x, y + r), c, 1);
    }
}

/// Colours: the face box, the map region, the contour, a low-confidence contour.
const FACE: [u8; 3] = [255, 220, 0];
const REGION: [u8; 3] = [90, 160, 255];
const LIPS: [u8; 3] = [0, 255, 120];
const DOUBT: [u8; 3] = [255, 60, 60];

/// Draw one frame's observation (and its map as an inset, top left).
pub fn draw(
    c: &mut Canvas,
    o: &Observation,
    face: Option<(f64, f64, f64, f64)>,
    map: Option<&LipMap>,
) {
    if let Some((x, y, w, h)) = face {
        c.rect(x, y, w, h, FACE);
    }
    if let Some(g) = o.grid {
        c.rect(g.x0, g.y0, g.w as f64 * g.step, g.h as f64 * g.step, REGION);
    }
    if let Some(m) = &o.mouth {
        let col = if o.confidence >= crate::series::MIN_CONFIDENCE {
            LIPS
        } else {
            DOUBT
        };
        let pts = contour(&m.params, 32);
        for k in 0..pts.len() {
            c.line(pts[k], pts[(k + 1) % pts.len()], col, 2);
        }
        // The measured inner gap, down the mouth's middle (it is read in picture columns).
        let p = &m.params;
        let g2 = 0.5 * m.gap;
        c.line((p.xc, p.yc - g2), (p.xc, p.yc + g2), [255, 255, 255], 1);
    }
    if let Some(map) = map {
        let g = map.grid;
        let s = 2usize;
        for j in 0..g.h {
            for i in 0..g.w {
                let v = (map.m[j * g.w + i] * 255.0) as u8;
                let col = if map.open[j * g.w + i] {
                    [40, 90, 255]
                } else {
                    [v, v / 2, v / 2]
                };
                for dy in 0..s {
                    for dx in 0..s {
                        c.dot((i * s + dx) as i64, (j * s + dy) as i64, col);
                    }
                }
            }
        }
    }
}
