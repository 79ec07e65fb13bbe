//! Height fields: the surface seen along one axis (the front, or a side) as a depth per grid
//! cell, rasterised from the triangles. The guesser measures the face on them, the admin's
//! views are their shaded pictures, and a click on a view is a point on them.

use glam::Vec3;
use serde::Serialize;

/// A height field of the surface seen along one axis: the front (+z, depth = z), or a side
/// (+x or −x, depth = ±x), over a regular grid.
#[derive(Debug, Clone)]
pub struct HeightField {
    /// Grid origin (first cell's lower corner) in the view's (a, b) plane.
    pub origin: (f32, f32),
    /// Cell size.
    pub cell: f32,
    /// Columns.
    pub w: usize,
    /// Rows (b grows with the row).
    pub h: usize,
    /// Depth per cell (NaN: nothing there).
    pub depth: Vec<f32>,
    /// Which view.
    pub view: View,
}

/// A view along an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// From the front: a = x, b = y, depth = z.
    Front,
    /// From the subject's left (+x): a = −z, b = y, depth = x.
    Left,
    /// From the subject's right (−x): a = z, b = y, depth = −x.
    Right,
}

impl View {
    fn project(self, p: Vec3) -> (f32, f32, f32) {
        match self {
            View::Front => (p.x, p.y, p.z),
            View::Left => (-p.z, p.y, p.x),
            View::Right => (p.z, p.y, -p.x),
        }
    }

    fn unproject(self, a: f32, b: f32, d: f32) -> Vec3 {
        match self {
            View::Front => Vec3::new(a, b, d),
            View::Left => Vec3::new(d, b, -a),
            View::Right => Vec3::new(-d, b, a),
        }
    }
}

impl HeightField {
    /// Rasterise the triangles whose three vertices pass `keep`.
    pub fn new(
        positions: &[Vec3],
        indices: &[u32],
        keep: &dyn Fn(usize) -> bool,
        view: View,
        cells_tall: usize,
    ) -> Option<Self> {
        // Each vertex is asked and projected once (a triangle list names each about six
        // times).
        let kept: Vec<bool> = (0..positions.len()).map(keep).collect();
        let proj: Vec<(f32, f32, f32)> = positions.iter().map(|p| view.project(*p)).collect();
        let mut lo = (f32::MAX, f32::MAX);
        let mut hi = (f32::MIN, f32::MIN);
        for (&(a, b, _), _) in proj.iter().zip(&kept).filter(|(_, k)| **k) {
            lo = (lo.0.min(a), lo.1.min(b));
            hi = (hi.0.max(a), hi.1.max(b));
        }
        if lo.0 >= hi.0 || lo.1 >= hi.1 {
            return None;
        }
        let cell = (hi.1 - lo.1) / cells_tall as f32;
        if !(cell.is_finite() && cell > 0.0 && (hi.0 - lo.0).is_finite()) {
            return None;
        }
        // A sliver of a model (far wider than tall) is cut at four times its height.
        let w = (((hi.0 - lo.0) / cell).ceil().min(4.0 * cells_tall as f32) as usize + 1)
            .min(4 * cells_tall);
        let h = cells_tall + 1;
        let mut depth = vec![f32::NAN; w * h];
        // Into grid units, in place.
        let grid: Vec<(f32, f32, f32)> = proj
            .into_iter()
            .map(|(a, b, d)| ((a - lo.0) / cell, (b - lo.1) / cell, d))
            .collect();
        for t in indices.chunks_exact(3) {
            let (i0, i1, i2) = (t[0] as usize, t[1] as usize, t[2] as usize);
            if !(kept[i0] && kept[i1] && kept[i2]) {
                continue;
            }
            let g = [grid[i0], grid[i1], grid[i2]];
            let area =
                (g[1].0 - g[0].0) * (g[2].1 - g[0].1) - (g[2].0 - g[0].0) * (g[1].1 - g[0].1);
            if area.abs() < 1e-12 {
                continue;
            }
            // The grid points (cell corners) inside the triangle's box: a triangle smaller
            // than a cell usually holds none and costs nothing more (a 96-cell view of a
            // 300k-triangle scan is mostly such).
            let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (g[0].0, g[0].0, g[0].1, g[0].1);
            for p in &g[1..] {
                lo_x = lo_x.min(p.0);
                hi_x = hi_x.max(p.0);
                lo_y = lo_y.min(p.1);
                hi_y = hi_y.max(p.1);
            }
            // Integer ceil and floor (f32::ceil is a libm call without SSE4.1).
            let ceil = |v: f32| {
                let t = v as i64;
                t.saturating_add(i64::from((t as f32) < v))
            };
            let floor = |v: f32| {
                let t = v as i64;
                t.saturating_sub(i64::from((t as f32) > v))
            };
            let (x0, y0) = (ceil(lo_x - 1e-3).max(0), ceil(lo_y - 1e-3).max(0));
            let (x1, y1) = (
                floor(hi_x + 1e-3).min(w as i64 - 1),
                floor(hi_y + 1e-3).min(h as i64 - 1),
            );
            if x0 > x1 || y0 > y1 {
                continue;
            }
            let (x0, x1, y0, y1) = (x0 as usize, x1 as usize, y0 as usize, y1 as usize);
            for yy in y0..=y1 {
                for xx in x0..=x1 {
                    let (px, py) = (xx as f32, yy as f32);
                    let w0 = ((g[1].0 - px) * (g[2].1 - py) - (g[2].0 - px) * (g[1].1 - py)) / area;
                    let w1 = ((g[2].0 - px) * (g[0].1 - py) - (g[0].0 - px) * (g[2].1 - py)) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < -1e-4 || w1 < -1e-4 || w2 < -1e-4 {
                        continue;
                    }
                    let d = w0 * g[0].2 + w1 * g[1].2 + w2 * g[2].2;
                    let c = &mut depth[yy * w + xx];
                    if c.is_nan() || d > *c {
                        *c = d;
                    }
                }
            }
        }
        Some(Self {
            origin: lo,
            cell,
            w,
            h,
            depth,
            view,
        })
    }

    /// Depth at (a, b), bilinear over the cells that have one.
    pub fn at(&self, a: f32, b: f32) -> Option<f32> {
        let gx = (a - self.origin.0) / self.cell;
        let gy = (b - self.origin.1) / self.cell;
        // Outside the grid, or not a number (a damaged file's coordinates): no depth. Checked
        // before the cast, which saturates, so that `x + 1` cannot overflow.
        if !(gx >= 0.0 && gy >= 0.0 && gx < self.w as f32 && gy < self.h as f32) {
            return None;
        }
        let (x, y) = (gx.floor() as usize, gy.floor() as usize);
        let (fx, fy) = (gx - x as f32, gy - y as f32);
        let mut acc = 0.0;
        let mut wsum = 0.0;
        for (dx, dy, wt) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let (cx, cy) = (x + dx, y + dy);
            if cx < self.w && cy < self.h {
                let d = self.depth[cy * self.w + cx];
                if !d.is_nan() && wt > 0.0 {
                    acc += wt * d;
                    wsum += wt;
                }
            }
        }
        (wsum > 1e-6).then(|| acc / wsum)
    }

    /// The surface point seen at (a, b).
    pub fn point(&self, a: f32, b: f32) -> Option<Vec3> {
        self.at(a, b).map(|d| self.view.unproject(a, b, d))
    }

    /// A point's (a, b) in this view.
    pub fn ab(&self, p: Vec3) -> (f32, f32) {
        let (a, b, _) = self.view.project(p);
        (a, b)
    }

    /// Shaded picture of the field (light from the upper left front), `scale` pixels a cell;
    /// RGBA, row 0 at the top.
    pub fn picture(&self, scale: usize) -> (usize, usize, Vec<u8>) {
        let (pw, ph) = (self.w * scale, self.h * scale);
        let mut rgba = vec![0u8; pw * ph * 4];
        let light = Vec3::new(-0.4, 0.5, 0.77).normalize();
        for py in 0..ph {
            for px in 0..pw {
                let a = self.origin.0 + (px as f32 + 0.5) / scale as f32 * self.cell;
                let b =
                    self.origin.1 + (self.h as f32 - (py as f32 + 0.5) / scale as f32) * self.cell;
                let o = (py * pw + px) * 4;
                let shade = match (
                    self.at(a, b),
                    self.at(a + self.cell, b),
                    self.at(a, b + self.cell),
                ) {
                    (Some(d), Some(dx), Some(dy)) => {
                        let n = Vec3::new(-(dx - d) / self.cell, -(dy - d) / self.cell, 1.0)
                            .normalize();
                        Some(0.15 + 0.85 * n.dot(light).max(0.0))
                    }
                    (Some(_), _, _) => Some(0.5),
                    _ => None,
                };
                let (r, g, bl) = match shade {
                    Some(s) => {
                        let v = (s * 235.0) as u8;
                        (v, (s * 215.0) as u8, (s * 200.0) as u8)
                    }
                    None => (28, 32, 40),
                };
                rgba[o..o + 4].copy_from_slice(&[r, g, bl, 255]);
            }
        }
        (pw, ph, rgba)
    }

    /// Picture pixel (row 0 at the top) of a model point, at `scale` pixels a cell.
    pub fn pixel_of(&self, p: Vec3, scale: usize) -> (f32, f32) {
        let (a, b) = self.ab(p);
        let px = (a - self.origin.0) / self.cell * scale as f32;
        let py = (self.h as f32 - (b - self.origin.1) / self.cell) * scale as f32;
        (px, py)
    }

    /// The surface point under a picture pixel (what a click on the view means).
    pub fn pick(&self, px: f32, py: f32, scale: usize) -> Option<Vec3> {
        let a = self.origin.0 + px / scale as f32 * self.cell;
        let b = self.origin.1 + (self.h as f32 - py / scale as f32) * self.cell;
        self.point(a, b)
    }
}
