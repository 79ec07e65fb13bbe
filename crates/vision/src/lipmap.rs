//! The lip probability map (spec §8.4): CIELAB (a*, b*) of the mouth region, two-cluster
//! spatial fuzzy c-means, log-odds, and the row prefix sums that make the contour cost a line
//! integral (spec §8.5, Green's theorem).

use crate::colour::Lab;
use crate::video::Frame;

/// Pseudo-hue (0–1) to a*'s units in the clustering features.
const PSEUDO_HUE_SCALE: f32 = 150.0;

/// Membership clamp (spec §8.4), so no pixel makes the joint probability 0.
const M_MIN: f32 = 0.02;
/// Log-odds of a pixel outside the region: as sure as the clamp allows that it is not lip.
pub const L_OUT: f64 = -3.891_820_3; // ln(0.02 / 0.98)

/// A sampling grid over the image: grid (i, j) is pixel (x0 + i·step, y0 + j·step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Left, pixels.
    pub x0: f64,
    /// Top, pixels.
    pub y0: f64,
    /// Pixels per grid cell.
    pub step: f64,
    /// Columns.
    pub w: usize,
    /// Rows.
    pub h: usize,
}

impl Grid {
    /// A grid covering [x0, x1) × [y0, y1) with cells of `step` pixels.
    pub fn cover(x0: f64, y0: f64, x1: f64, y1: f64, step: f64) -> Grid {
        let w = (((x1 - x0) / step).ceil() as usize).clamp(4, 512);
        let h = (((y1 - y0) / step).ceil() as usize).clamp(4, 512);
        Grid { x0, y0, step, w, h }
    }

    /// Image pixel → grid coordinates.
    pub fn to_grid(&self, (x, y): (f64, f64)) -> (f64, f64) {
        ((x - self.x0) / self.step, (y - self.y0) / self.step)
    }

    /// Grid coordinates → image pixel.
    pub fn to_image(&self, (gx, gy): (f64, f64)) -> (f64, f64) {
        (self.x0 + gx * self.step, self.y0 + gy * self.step)
    }
}

/// The two cluster centres in (a*, scaled pseudo-hue), kept between frames as a warm start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centres {
    /// Lip centre.
    pub lip: [f32; 2],
    /// Skin centre.
    pub skin: [f32; 2],
}

/// The map of one frame's mouth region.
#[derive(Debug, Clone)]
pub struct LipMap {
    /// Where it is.
    pub grid: Grid,
    /// Lip membership per cell (row-major), clamped to [0.02, 0.98].
    pub m: Vec<f32>,
    /// Membership with the mouth opening filled (what the outer contour should enclose).
    pub filled: Vec<f32>,
    /// Cells that look like the inside of an open mouth (dark, or teeth).
    pub open: Vec<bool>,
    /// Row prefix sums of the filled map's log-odds, `w + 1` per row.
    prefix: Vec<f64>,
    /// The centres found.
    pub centres: Centres,
    /// FCM iterations used.
    pub iterations: usize,
}

/// Build the map on `grid` (spec §8.4), starting from `warm` centres when given, the lip
/// membership weighted by where the mouth is expected when `prior` is given: an elliptical
/// Gaussian (centre and radii in pixels), so lip-coloured clothing or cheeks at the region's
/// edge do not pull the contour.
pub fn lip_map(
    frame: &Frame,
    grid: Grid,
    lab: &Lab,
    warm: Option<Centres>,
    prior: Option<((f64, f64), (f64, f64))>,
) -> LipMap {
    let conv = frame.colour.converter();
    let n = grid.w * grid.h;
    let mut feat = Vec::with_capacity(n);
    let mut hue = Vec::with_capacity(n);
    let mut light = Vec::with_capacity(n);
    let mut chroma = Vec::with_capacity(n);
    for j in 0..grid.h {
        for i in 0..grid.w {
            let (x, y) = grid.to_image((i as f64, j as f64));
            let xi = x.round().clamp(0.0, (frame.width - 1) as f64) as usize;
            let yi = y.round().clamp(0.0, (frame.height - 1) as f64) as usize;
            let rgb = frame.rgb(&conv, xi, yi);
            let l = lab.lab(rgb);
            // (a*, pseudo-hue) rather than the spec's (a*, b*): on both clips the pseudo-hue
            // R/(R+G) separates lip from skin better than b* (d20: opening r 0.67 → 0.72,
            // width 0.67 → 0.74); scaled to a*'s range.
            let ph = rgb[0] as f32 / (rgb[0] as f32 + rgb[1] as f32 + 1.0);
            feat.push([l[1], PSEUDO_HUE_SCALE * ph]);
            light.push(l[0]);
            chroma.push((l[1] * l[1] + l[2] * l[2]).sqrt());
            hue.push(rgb[0] as f32 / (rgb[0] as f32 + rgb[1] as f32 + 1.0));
        }
    }
    // The inside of an open mouth (dark, or teeth: bright and grey) is neither lip nor skin;
    // clustered with them it becomes the contrast FCM finds and lip and skin fall together.
    // Those cells are set aside as "not lip" and the fill below puts them inside the mouth.
    let med = |v: &[f32]| {
        let mut s = v.to_vec();
        let mid = s.len() / 2;
        *s.select_nth_unstable_by(mid, f32::total_cmp).1
    };
    let (ml, mc) = (med(&light), med(&chroma));
    // Green or blue cells (a* < 0: a backdrop, foliage, clothing) are neither lip nor skin
    // either; they are set aside the same way.
    let inside: Vec<bool> = (0..n)
        .map(|k| {
            light[k] < 0.55 * ml
                || (light[k] > ml + 8.0 && chroma[k] < 0.55 * mc)
                || feat[k][0] < 0.0
        })
        .collect();
    // The skin's slow change across the region taken out of both features: a face lit from
    // one side or turned has skin on its shadowed cheek as red as the lips, and the fit's
    // contour slid onto it (d11: the mouth's centre 0.07 face widths off, width r −0.04;
    // detrended, 0.007 and 0.66). A departure from spec §8.4, which clusters raw chroma.
    for c in 0..2 {
        let ch: Vec<f32> = feat.iter().map(|f| f[c]).collect();
        let trend = skin_plane(&ch, &inside, grid.w, grid.h);
        for (f, t) in feat.iter_mut().zip(&trend) {
            f[c] -= t;
        }
    }
    let mut centres = warm.unwrap_or_else(|| seed(&feat, &hue, &inside));
    let mut u = vec![0.5f32; n];
    let mut h = vec![0f32; n];
    let mut rows = vec![0f32; n];
    let mut fresh = vec![0f32; n];
    let counts: Vec<f32> = (0..n)
        .map(|k| count3(k % grid.w, k / grid.w, grid.w, grid.h))
        .collect();
    let mut iterations = 0;
    for it in 0..50 {
        iterations = it + 1;
        // Memberships (m = 2 with squared distances: u_lip = D_skin / (D_lip + D_skin)).
        // Whether any membership moved by 1e-3 (a flag, not the largest move: the same test,
        // and the loop vectorises).
        let mut moved = false;
        let d2 = |f: [f32; 2], c: [f32; 2]| (f[0] - c[0]).powi(2) + (f[1] - c[1]).powi(2) + 1e-6;
        // Computed for every cell and then masked, so the loop has no branch and runs four
        // cells at a time (the same values: lip_map was a sixth of the analysis).
        for ((v, &f), &out) in fresh.iter_mut().zip(&feat).zip(&inside) {
            let (dl, ds) = (d2(f, centres.lip), d2(f, centres.skin));
            let x = ds / (dl + ds);
            *v = if out { 0.0 } else { x };
        }
        // Spatial step (Chuang et al.): weight by the 3×3 neighbourhood's memberships.
        box3(&fresh, grid.w, grid.h, &mut rows, &mut h);
        for k in 0..n {
            let (hl, hs) = (h[k], counts[k] - h[k]);
            let a = fresh[k] * hl;
            let b = (1.0 - fresh[k]) * hs;
            let x = a / (a + b);
            let v = if inside[k] {
                0.0
            } else if a + b > 0.0 {
                x
            } else {
                fresh[k]
            };
            moved |= (v - u[k]).abs() >= 1e-3;
            u[k] = v;
        }
        // Centres.
        let (mut sl, mut ss) = ([0f32; 2], [0f32; 2]);
        let (mut wl, mut ws) = (0f32, 0f32);
        for ((f, &v), &out) in feat.iter().zip(&u).zip(&inside) {
            if out {
                continue;
            }
            let (a, b) = (v * v, (1.0 - v) * (1.0 - v));
            sl[0] += a * f[0];
            sl[1] += a * f[1];
            ss[0] += b * f[0];
            ss[1] += b * f[1];
            wl += a;
            ws += b;
        }
        if wl > 0.0 && ws > 0.0 {
            centres.lip = [sl[0] / wl, sl[1] / wl];
            centres.skin = [ss[0] / ws, ss[1] / ws];
        }
        if !moved {
            break;
        }
    }
    // The lip cluster is the one with the larger a*.
    if centres.skin[0] > centres.lip[0] {
        std::mem::swap(&mut centres.lip, &mut centres.skin);
        for (v, &out) in u.iter_mut().zip(&inside) {
            if !out {
                *v = 1.0 - *v;
            }
        }
    }
    if let Some(((cx, cy), (rx, ry))) = prior {
        // exp(−½(dx² + dy²)) as a column factor times a row factor: one exp per column and
        // per row instead of per cell.
        let col: Vec<f64> = (0..grid.w)
            .map(|i| {
                let x = grid.to_image((i as f64, 0.0)).0;
                (-0.5 * ((x - cx) / rx).powi(2)).exp()
            })
            .collect();
        for j in 0..grid.h {
            let y = grid.to_image((0.0, j as f64)).1;
            let row = (-0.5 * ((y - cy) / ry).powi(2)).exp();
            for (v, c) in u[j * grid.w..(j + 1) * grid.w].iter_mut().zip(&col) {
                *v *= (c * row) as f32;
            }
        }
    }
    // For the gap, "inside" is judged against the lips themselves: darker than most lip
    // cells (the shadow of the mouth, the dark tongue) or teeth. Dark-lipped people would
    // otherwise have no opening at all.
    let lip_l: Vec<f32> = (0..n).filter(|&k| u[k] > 0.5).map(|k| light[k]).collect();
    let open = if lip_l.is_empty() {
        inside
    } else {
        let ll = med(&lip_l);
        // Clearly darker than the lips (0.6 of their median L*): a lip in shadow is darker
        // than the lit one but not that dark (0.8 read d11's shadowed upper lip as an open
        // mouth: opening r 0.25; 0.6: 0.44, and d20 0.70 → 0.80).
        (0..n)
            .map(|k| {
                let teeth = light[k] > ml + 8.0 && chroma[k] < 0.55 * mc;
                let dark = light[k] < 0.6 * ll;
                feat[k][0] >= 0.0 && (teeth || dark)
            })
            .collect()
    };
    let m: Vec<f32> = u.iter().map(|v| v.clamp(M_MIN, 1.0 - M_MIN)).collect();
    let mut map = LipMap::from_membership(grid, m, centres);
    map.iterations = iterations;
    map.open = open;
    map
}

impl LipMap {
    /// A map from memberships: the opening filled, log-odds, prefix sums.
    pub fn from_membership(grid: Grid, m: Vec<f32>, centres: Centres) -> LipMap {
        let m: Vec<f32> = m.into_iter().map(|v| v.clamp(M_MIN, 1.0 - M_MIN)).collect();
        let filled = fill_opening(&m, grid.w, grid.h);
        let mut prefix = vec![0f64; (grid.w + 1) * grid.h];
        for j in 0..grid.h {
            let row = &mut prefix[j * (grid.w + 1)..(j + 1) * (grid.w + 1)];
            for i in 0..grid.w {
                let p = filled[j * grid.w + i] as f64;
                row[i + 1] = row[i] + (p / (1.0 - p)).ln();
            }
        }
        let open = vec![false; grid.w * grid.h];
        LipMap {
            grid,
            m,
            filled,
            open,
            prefix,
            centres,
            iterations: 0,
        }
    }
}

/// First-frame seeds (spec §8.4): the top 20 % by pseudo-hue R/(R+G) for lip, the bottom 50 %
/// for skin.
fn seed(feat: &[[f32; 2]], hue: &[f32], inside: &[bool]) -> Centres {
    let mut idx: Vec<usize> = (0..feat.len()).filter(|&k| !inside[k]).collect();
    idx.sort_by(|&a, &b| hue[b].total_cmp(&hue[a]));
    let mean = |ks: &[usize]| {
        let mut s = [0f32; 2];
        for &k in ks {
            s[0] += feat[k][0];
            s[1] += feat[k][1];
        }
        let n = ks.len().max(1) as f32;
        [s[0] / n, s[1] / n]
    };
    let n = idx.len();
    Centres {
        lip: mean(&idx[..(n / 5).max(1)]),
        skin: mean(&idx[n / 2..]),
    }
}

/// The skin's slow change across the region (shading, a turned face): a plane fitted to
/// the cells by least squares, twice, the second time without the reddest quarter (the
/// lips and what else stands out), evaluated everywhere.
fn skin_plane(v: &[f32], skip: &[bool], w: usize, h: usize) -> Vec<f32> {
    // The cells' coordinates in [-1, 1], once.
    let xs: Vec<f64> = (0..w).map(|i| i as f64 / w as f64 * 2.0 - 1.0).collect();
    let ys: Vec<f64> = (0..h).map(|j| j as f64 / h as f64 * 2.0 - 1.0).collect();
    let fit = |use_cell: &dyn Fn(usize) -> bool| {
        // Normal equations for v ≈ a + b·x + c·y (symmetric: six sums).
        let (mut n, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0f64, 0., 0., 0., 0., 0.);
        let mut r = [0f64; 3];
        for (j, &y) in ys.iter().enumerate() {
            for (i, &x) in xs.iter().enumerate() {
                let k = j * w + i;
                if skip[k] || !use_cell(k) {
                    continue;
                }
                let vk = v[k] as f64;
                r[0] += vk;
                r[1] += x * vk;
                r[2] += y * vk;
                n += 1.0;
                sx += x;
                sy += y;
                sxx += x * x;
                sxy += x * y;
                syy += y * y;
            }
        }
        solve3([[n, sx, sy], [sx, sxx, sxy], [sy, sxy, syy]], r)
    };
    let eval = |p: [f64; 3], k: usize| (p[0] + p[1] * xs[k % w] + p[2] * ys[k / w]) as f32;
    let first = fit(&|_| true);
    let resid: Vec<f32> = (0..v.len()).map(|k| v[k] - eval(first, k)).collect();
    let mut res: Vec<f32> = (0..v.len())
        .filter(|&k| !skip[k])
        .map(|k| resid[k])
        .collect();
    if res.is_empty() {
        return vec![0.0; v.len()];
    }
    let q = res.len() * 3 / 4;
    let cut = *res.select_nth_unstable_by(q, f32::total_cmp).1;
    let second = fit(&|k| resid[k] < cut);
    (0..v.len()).map(|k| eval(second, k)).collect()
}

/// 3×3 linear solve by Cramer's rule (zero when singular).
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> [f64; 3] {
    let det = |a: [[f64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let d = det(m);
    if d.abs() < 1e-12 {
        return [0.0; 3];
    }
    let mut out = [0.0; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let mut a = m;
        for row in 0..3 {
            a[row][c] = r[row];
        }
        *o = det(a) / d;
    }
    out
}

/// 3×3 sums (clipped at the edges), separably: along the rows into `rows`, then down.
fn box3(u: &[f32], w: usize, h: usize, rows: &mut [f32], out: &mut [f32]) {
    for j in 0..h {
        let r = &u[j * w..(j + 1) * w];
        let o = &mut rows[j * w..(j + 1) * w];
        for i in 0..w {
            let mut s = r[i];
            if i > 0 {
                s += r[i - 1];
            }
            if i + 1 < w {
                s += r[i + 1];
            }
            o[i] = s;
        }
    }
    for j in 0..h {
        for i in 0..w {
            let k = j * w + i;
            let mut s = rows[k];
            if j > 0 {
                s += rows[k - w];
            }
            if j + 1 < h {
                s += rows[k + w];
            }
            out[k] = s;
        }
    }
}

fn count3(i: usize, j: usize, w: usize, h: usize) -> f32 {
    let cx = (i + 1).min(w - 1) - i.saturating_sub(1) + 1;
    let cy = (j + 1).min(h - 1) - j.saturating_sub(1) + 1;
    (cx * cy) as f32
}

/// An open mouth is dark or shows teeth, neither of which is lip-coloured; the outer contour
/// must still enclose it. In each column, cells between the first and the last lip cells
/// (runs of two, so single noisy cells do not count) are filled. A departure from the spec's
/// two-region map, which assumes a closed mouth.
fn fill_opening(m: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = m.to_vec();
    for i in 0..w {
        let lip = |j: usize| m[j * w + i] > 0.5 && j + 1 < h && m[(j + 1) * w + i] > 0.5;
        let top = (0..h).find(|&j| lip(j));
        let bottom = (0..h).rev().find(|&j| j >= 1 && lip(j - 1));
        if let (Some(a), Some(b)) = (top, bottom) {
            for j in a..=b {
                let k = j * w + i;
                out[k] = out[k].max(0.9);
            }
        }
    }
    out
}

impl LipMap {
    /// F(X, Y) = Σ_{x' < X} L(x', ⌊Y⌋), linear in X; outside the grid every cell counts as
    /// [`L_OUT`].
    #[inline]
    pub fn f(&self, x: f64, y: f64) -> f64 {
        let g = &self.grid;
        if y < 0.0 || y >= g.h as f64 {
            return x * L_OUT;
        }
        let row = &self.prefix[(y as usize) * (g.w + 1)..(y as usize + 1) * (g.w + 1)];
        if x <= 0.0 {
            return x * L_OUT;
        }
        if x >= g.w as f64 {
            return row[g.w] + (x - g.w as f64) * L_OUT;
        }
        let i = x as usize;
        let fr = x - i as f64;
        row[i] + fr * (row[i + 1] - row[i])
    }

    /// J = ∮ F dY over a closed polygon in grid coordinates (spec §8.5), midpoint rule per
    /// edge. For a polygon traversed clockwise on screen (y down) this is Σ L inside.
    pub fn integral(&self, poly: &[(f64, f64)]) -> f64 {
        let mut j = 0.0;
        let Some(&first) = poly.first() else {
            return 0.0;
        };
        // Edges in order, the closing one last (the sum's order is kept: the tracks are
        // sensitive to its rounding through the warm starts).
        let mut a = first;
        for &b in poly[1..].iter().chain(std::iter::once(&first)) {
            let dy = b.1 - a.1;
            // Split long edges so the row structure of F is followed. Most of a mouth's edges
            // span less than a row: those take the midpoint at once (the same arithmetic as
            // the split with one step, which was a fifth of this function's time in divisions).
            if dy.abs() <= 1.0 {
                j += self.f(a.0 + 0.5 * (b.0 - a.0), a.1 + 0.5 * dy) * dy;
            } else {
                let steps = (dy.abs().ceil() as usize).clamp(1, 64);
                let mut t0 = 0.0;
                for s in 0..steps {
                    let t1 = (s + 1) as f64 / steps as f64;
                    let tm = 0.5 * (t0 + t1);
                    j += self.f(a.0 + tm * (b.0 - a.0), a.1 + tm * dy) * dy * (t1 - t0);
                    t0 = t1;
                }
            }
            a = b;
        }
        j
    }

    /// Membership at grid coordinates (nearest cell; 0.02 outside).
    pub fn at(&self, x: f64, y: f64) -> f32 {
        let g = &self.grid;
        if x < 0.0 || y < 0.0 || x >= g.w as f64 || y >= g.h as f64 {
            return M_MIN;
        }
        self.m[(y as usize) * g.w + x as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: usize, h: usize, p: f32) -> LipMap {
        let grid = Grid {
            x0: 0.0,
            y0: 0.0,
            step: 1.0,
            w,
            h,
        };
        let c = Centres {
            lip: [0.0; 2],
            skin: [0.0; 2],
        };
        LipMap::from_membership(grid, vec![p; w * h], c)
    }

    #[test]
    fn greens_theorem_gives_the_area_when_every_pixel_counts_one() {
        // L ≡ ln 19 everywhere (p = 0.95, above the fill level, so the fill changes nothing).
        let l = (19.0f64).ln();
        let map = flat(100, 100, 0.95);
        // A 20×10 rectangle traversed left→right along the top, then back along the bottom
        // (the order the lip contour uses: upper lip left to right, lower lip right to left).
        let poly = [(30.0, 40.0), (50.0, 40.0), (50.0, 50.0), (30.0, 50.0)];
        let j = map.integral(&poly) / l;
        assert!((j - 200.0).abs() < 0.5, "J = {j}");
        // A circle of radius 20: area 1256.6.
        let circle: Vec<(f64, f64)> = (0..128)
            .map(|k| {
                let a = k as f64 / 128.0 * std::f64::consts::TAU;
                (50.0 + 20.0 * a.cos(), 50.0 + 20.0 * a.sin())
            })
            .collect();
        let j = map.integral(&circle) / l;
        assert!((j - 1256.6).abs() / 1256.6 < 0.01, "J = {j}");
    }

    #[test]
    fn outside_the_grid_counts_as_not_lip() {
        let e = std::f32::consts::E;
        let map = flat(10, 10, e / (1.0 + e));
        let poly = [(20.0, 20.0), (30.0, 20.0), (30.0, 30.0), (20.0, 30.0)];
        let j = map.integral(&poly);
        assert!((j - 100.0 * L_OUT).abs() < 0.5, "J = {j}");
    }

    #[test]
    fn an_open_mouth_is_filled_between_the_lips_but_not_above_or_below() {
        // One column: skin, lip, lip, dark, dark, dark, lip, lip, skin.
        let col = [0.1, 0.9, 0.9, 0.05, 0.05, 0.05, 0.9, 0.9, 0.1];
        let f = fill_opening(&col, 1, col.len());
        assert_eq!(f[0], 0.1);
        assert!(f[3..6].iter().all(|&v| v >= 0.9));
        assert_eq!(f[8], 0.1);
    }
}
