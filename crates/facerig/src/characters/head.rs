//! The head: a loft of cross-sections with sculpted features, hair and the lip outline.

use super::*;

pub(super) fn srgb_to_linear(c: [f32; 3]) -> Vec3 {
    let f = |v: f32| {
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    Vec3::new(f(c[0]), f(c[1]), f(c[2]))
}

pub(super) fn smooth(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

pub(super) fn gauss(d: f32, s: f32) -> f32 {
    (-(d * d) / (2.0 * s * s)).exp()
}

/// Mouth geometry shared by the surface, the colours and the landmarks.
pub(super) const MOUTH_Y: f32 = -4.1;
pub(super) const W0: f32 = 2.25;

/// Cross-section keys (t, y, half-width, front depth, back depth).
pub(super) const KEYS: [[f32; 5]; 17] = [
    [0.00, 11.9, 0.0, 0.0, 0.0],
    [0.03, 11.75, 2.2, 2.6, 3.0],
    [0.09, 11.0, 4.8, 5.6, 6.2],
    [0.17, 9.4, 6.6, 7.8, 8.6],
    [0.26, 7.2, 7.4, 8.9, 9.7],
    [0.35, 4.6, 7.6, 9.3, 9.9],
    [0.43, 2.3, 7.5, 9.1, 9.7],
    [0.51, 0.0, 7.3, 9.1, 9.3],
    [0.59, -2.2, 6.9, 9.0, 8.5],
    [0.67, -4.1, 6.3, 8.8, 7.6],
    [0.75, -6.2, 5.5, 8.4, 6.8],
    [0.81, -7.7, 4.0, 7.7, 6.2],
    [0.85, -8.6, 3.0, 6.4, 5.9],
    [0.89, -9.2, 4.3, 4.6, 5.6],
    [0.94, -11.5, 4.6, 4.5, 5.3],
    [0.975, -14.0, 6.5, 5.5, 5.8],
    [1.00, -16.0, 13.5, 6.5, 6.5],
];
pub(super) const MOUTH_T: f32 = 0.67;

pub(super) fn profile(t: f32, sp: &CharacterSpec) -> (f32, f32, f32, f32) {
    let mut i = 0;
    while i + 2 < KEYS.len() && KEYS[i + 1][0] < t {
        i += 1;
    }
    let (a, b) = (KEYS[i], KEYS[i + 1]);
    // Catmull–Rom through neighbouring keys for smooth silhouettes.
    let p0 = if i == 0 { a } else { KEYS[i - 1] };
    let p3 = if i + 2 < KEYS.len() { KEYS[i + 2] } else { b };
    let u = ((t - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
    let cr = |k: usize| {
        let (v0, v1, v2, v3) = (p0[k], a[k], b[k], p3[k]);
        0.5 * ((2.0 * v1)
            + (-v0 + v2) * u
            + (2.0 * v0 - 5.0 * v1 + 4.0 * v2 - v3) * u * u
            + (-v0 + 3.0 * v1 - 3.0 * v2 + v3) * u * u * u)
    };
    let y = cr(1);
    let mut w = cr(2).max(0.0) * sp.width;
    // Jaw width below the cheekbones.
    if y < 0.0 && y > -11.0 {
        w *= 1.0 + (sp.jaw - 1.0) * smooth(0.0, -5.0, y);
    }
    (y, w, cr(3).max(0.0), cr(4).max(0.0))
}

/// The rest lip shape the vermilion is painted from (§8.3 model, y up).
pub(super) fn lip_shape(sp: &CharacterSpec) -> LipShape {
    LipShape {
        w: W0 as f64,
        h1: (0.95 * sp.lip_full) as f64,
        h2: (0.78 * sp.lip_full) as f64,
        x_off: 0.42,
        delta: 0.35,
        s: 0.0,
    }
}

/// Sculpted front features as a z offset at (x, y); `front` fades them around the sides.
pub(super) fn features(x: f32, y: f32, sp: &CharacterSpec) -> f32 {
    let ax = x.abs();
    let mut dz = 0.0;
    // Brow ridge.
    dz += 0.55 * gauss(y - 4.3, 0.7) * smooth(6.0, 3.5, ax);
    // Eye sockets (eyes sit in them).
    let es = sp.eye;
    dz -= 1.7 * gauss(ax - 3.05, 1.0 * es) * gauss(y - 2.35, 0.78 * es);
    // Nose: bridge to tip, then back to the philtrum.
    let n = sp.nose;
    let prof = if y > 3.2 {
        0.0
    } else if y > -0.6 {
        let k = (3.2 - y) / 3.8;
        n * (0.35 + 2.3 * k * k)
    } else {
        let k = ((y + 0.6) / -1.1).clamp(0.0, 1.0);
        n * 2.65 * (1.0 - k * k).max(0.0)
    };
    let sig = 0.55 + 0.65 * smooth(3.0, -0.8, y) * n;
    dz += prof * gauss(ax, sig);
    // Alar wings and nostril shadows.
    dz += 0.85 * n * gauss(ax - 1.25 * n, 0.5) * gauss(y + 0.95, 0.45);
    // Cheeks.
    dz += 0.55 * gauss(ax - 4.0, 1.5) * gauss(y + 0.6, 1.4);
    // Mouth region: muzzle forward, lips.
    dz += 0.45 * gauss(ax, 2.6) * gauss(y - MOUTH_Y, 1.7);
    let ls = lip_shape(sp);
    let t = (x as f64).clamp(-ls.w, ls.w);
    let inside = (1.0 - (ax / W0).powi(2)).max(0.0);
    if y >= MOUTH_Y {
        let top = ls.upper_y(t) as f32;
        let d = y - MOUTH_Y;
        dz += 0.55
            * sp.lip_full
            * inside.sqrt()
            * smooth(top + 0.25, top - 0.1, d)
            * (0.6 + 0.4 * (d / top.max(0.1)).min(1.0));
    } else {
        let bot = -(ls.lower_y(t) as f32);
        let d = MOUTH_Y - y;
        dz += 0.5
            * sp.lip_full
            * inside.sqrt()
            * smooth(bot + 0.25, bot - 0.15, d)
            * (0.5 + 0.5 * (d / bot.max(0.1)).min(1.0));
    }
    // Slight groove along the mouth line and the labiomental fold.
    dz -= 0.12 * gauss(y - MOUTH_Y, 0.12) * smooth(W0 + 0.3, W0 - 0.3, ax);
    dz -= 0.25 * gauss(y - (MOUTH_Y - 1.9), 0.4) * gauss(ax, 1.4);
    // Chin.
    dz += 0.55 * gauss(ax, 1.4) * gauss(y + 7.1, 0.9);
    dz
}

/// The lips' outer outline (spec §8.3 shape at rest) as a row of vertices: in each front column
/// the row nearest the outline is moved onto it (at most half a row), so the lip colour's
/// border runs along mesh edges instead of stepping from column to column (with the outline
/// cutting across cells, the upper lip's border was a sawtooth). `None`: leave the row.
pub(super) fn lip_outline_row(
    row_y: &[f32],
    r: usize,
    mouth_row: usize,
    x: f32,
    cos_phi: f32,
    ls: &LipShape,
) -> Option<f32> {
    if cos_phi < 0.5 || x.abs() as f64 >= ls.w || r == mouth_row || r == mouth_row + 1 {
        return None;
    }
    let tt = x as f64;
    // Rows of the upper lip are above the slit (0..=mouth_row), the lower lip's below it. The
    // slit's own rows are candidates but never move: near the corners the outline meets them.
    let (target, rows) = if r < mouth_row {
        (MOUTH_Y + ls.upper_y(tt) as f32, 0..mouth_row + 1)
    } else {
        (MOUTH_Y + ls.lower_y(tt) as f32, mouth_row + 1..row_y.len())
    };
    let nearest = rows.min_by(|&a, &b| {
        (row_y[a] - target)
            .abs()
            .total_cmp(&(row_y[b] - target).abs())
    })?;
    (nearest == r).then_some(target)
}

/// Row parameters t, densest across the face, with the mouth row duplicated.
pub(super) fn row_params(n: usize) -> (Vec<f32>, usize) {
    // Integrate a density that is 3.2× higher between brow and chin.
    let m = 2000;
    let dens = |t: f32| 1.0 + 2.2 * smooth(0.24, 0.33, t) * smooth(0.88, 0.8, t);
    let mut cum = vec![0.0f32; m + 1];
    for i in 0..m {
        let t = (i as f32 + 0.5) / m as f32;
        cum[i + 1] = cum[i] + dens(t);
    }
    let total = cum[m];
    let mut ts: Vec<f32> = (0..n)
        .map(|k| {
            let target = total * k as f32 / (n - 1) as f32;
            let j = cum.partition_point(|&c| c < target).min(m);
            j as f32 / m as f32
        })
        .collect();
    let mr = ts
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - MOUTH_T).abs().total_cmp(&(b.1 - MOUTH_T).abs()))
        .map(|(i, _)| i)
        .unwrap_or(0);
    ts[mr] = MOUTH_T;
    ts.insert(mr + 1, MOUTH_T);
    (ts, mr)
}

pub(super) fn col_phi(j: usize, cols: usize) -> f32 {
    let s = 2.0 * j as f32 / cols as f32 - 1.0; // −1..1, 0 = front
    let a = 0.42;
    PI * (a * s + (1.0 - a) * s * s * s)
}

pub(super) fn hair_mask(sp: &CharacterSpec, x: f32, y: f32, phi: f32) -> f32 {
    let c = phi.cos();
    let side = phi.sin().abs();
    match sp.style {
        HairStyle::Short => {
            let front = 7.4 + 0.5 * (x * 0.5).powi(2).min(1.0);
            let line = if c > 0.0 {
                front - side * 4.5 * smooth(0.2, 0.9, side)
            } else {
                3.0 - (-c) * 6.5
            };
            smooth(line - 0.25, line + 0.25, y) * smooth(-9.5, -7.0, y)
        }
        HairStyle::Bob => {
            let fringe = 5.6 + 0.35 * (x * 1.3).sin().abs();
            let line = if c > 0.45 {
                fringe
            } else {
                -5.5 + 11.1 * smooth(0.3, 0.55, c)
            };
            let m = smooth(line - 0.2, line + 0.2, y);
            // Keep the face clear.
            let face = 1.0 - smooth(0.55, 0.75, c) * smooth(5.2, 4.8, y);
            m * face.clamp(0.0, 1.0) * smooth(-9.3, -8.6, y)
        }
        HairStyle::Beanie => {
            let line = 6.3 - 0.6 * side;
            smooth(line - 0.1, line + 0.1, y)
        }
    }
}

pub(super) fn build_head(sp: &CharacterSpec, grid_rows: usize, cols: usize) -> Mesh {
    let (ts, mouth_row) = row_params(grid_rows);
    let rows = ts.len();
    let skin = srgb_to_linear(sp.skin);
    let hair = srgb_to_linear(sp.hair);
    let lipc = srgb_to_linear(sp.lips);
    let cloth = srgb_to_linear(sp.cloth);
    let ls = lip_shape(sp);
    let row_y: Vec<f32> = ts.iter().map(|&t| profile(t, sp).0).collect();
    let mut m = Mesh::default();
    for (r, &t) in ts.iter().enumerate() {
        let (y0, w, f, b) = profile(t, sp);
        for j in 0..cols {
            let phi = col_phi(j, cols);
            let (s, c) = phi.sin_cos();
            let depth = if c >= 0.0 { f } else { b };
            let x = w * s;
            let mut z = depth * c;
            let outline = lip_outline_row(&row_y, r, mouth_row, x, c, &ls);
            let y = outline.unwrap_or(y0);
            let front = smooth(0.05, 0.55, c);
            if y > -9.0 {
                z += features(x, y, sp) * front;
            }
            let mut p = Vec3::new(x, y, z);
            // Hair or hat: thickness outward, colour.
            let hm = if y > -12.0 {
                hair_mask(sp, x, y, phi)
            } else {
                0.0
            };
            let thick = match sp.style {
                HairStyle::Short => 0.35,
                HairStyle::Bob => 0.9,
                HairStyle::Beanie => 0.9,
            };
            let radial = Vec3::new(p.x, (p.y - 1.0).max(0.0) * 0.8, p.z).normalize_or_zero();
            p += radial * (thick * hm);
            let mut col = skin;
            // Cheek blush and lip colour.
            col = col.lerp(
                skin * Vec3::new(1.05, 0.86, 0.86),
                0.5 * gauss(x.abs() - 3.8, 1.3) * gauss(y + 0.8, 1.1) * front,
            );
            let mut gloss = 0.08;
            let dy = (y - MOUTH_Y) as f64;
            let tt = (x as f64).clamp(-ls.w, ls.w);
            // How far inside the lip outline (negative: outside), vertically, or from the
            // corner. The lip colour ramps over one row around the outline, so the border runs
            // along the outline between vertices instead of snapping to whole cells.
            let inside = {
                let v = if r <= mouth_row {
                    ls.upper_y(tt) - dy
                } else {
                    dy - ls.lower_y(tt)
                };
                v.min(ls.w - x.abs() as f64)
            };
            let spacing = {
                let (a, b) = (r.saturating_sub(1), (r + 1).min(rows - 1));
                ((row_y[a] - row_y[b]).abs() / (b - a).max(1) as f32).max(1e-3) as f64
            };
            // (A vertex moved onto the outline has inside = 0: half lip, half skin.)
            let lip = if front > 0.5 {
                (0.5 + inside / spacing).clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
            if lip > 0.0 {
                col = col.lerp(lipc, lip);
                gloss += (0.45 - gloss) * lip;
            }
            // Eyebrows.
            let ax = x.abs();
            let brow_y = 4.35 + 0.45 * (1.0 - ((ax - 3.0) / 2.2).powi(2)).max(0.0) - 0.1;
            let bw = 0.32 * smooth(5.4, 3.0, ax) + 0.08;
            let brow = smooth(bw, bw * 0.6, (y - brow_y).abs())
                * smooth(0.9, 1.3, ax)
                * smooth(5.6, 5.0, ax)
                * front;
            col = col.lerp(hair, 0.9 * brow);
            // Raised with the mask itself: a threshold here left a step along the brow's edge.
            p.z += 0.1 * brow;
            // Nostrils.
            let nost = gauss(ax - 0.62 * sp.nose, 0.22) * gauss(y + 1.45, 0.16) * front;
            col = col.lerp(skin * 0.45, 0.7 * nost);
            if hm > 0.0 {
                let strand = 0.85 + 0.15 * ((phi * 40.0).sin() * (y * 3.0).cos());
                let hc = match sp.style {
                    HairStyle::Beanie => {
                        cloth
                            * (0.8 + 0.2 * (phi * 36.0).sin().abs())
                            * if y < 7.3 { 0.85 } else { 1.0 }
                    }
                    _ => hair * strand,
                };
                col = col.lerp(hc, hm);
                gloss = gloss * (1.0 - hm)
                    + hm * if sp.style == HairStyle::Beanie {
                        0.02
                    } else {
                        0.2
                    };
            }
            if y < -12.3 {
                col = cloth;
                gloss = 0.02;
            }
            m.positions.push(p);
            m.colors.push(col);
            m.gloss.push(gloss);
            m.parts.push(Part::Skin);
            m.lip_hint.push(LipTag::None);
        }
    }
    // Quads; skip the slit between the two mouth rows inside the corners.
    for r in 0..rows - 1 {
        for j in 0..cols {
            let j2 = (j + 1) % cols;
            let a = (r * cols + j) as u32;
            let b = (r * cols + j2) as u32;
            let c = ((r + 1) * cols + j) as u32;
            let d = ((r + 1) * cols + j2) as u32;
            if r == mouth_row {
                let xa = m.positions[a as usize].x;
                let xb = m.positions[b as usize].x;
                let za = m.positions[a as usize].z;
                if za > 0.0 && xa.abs() < W0 && xb.abs() < W0 {
                    continue;
                }
            }
            // Counter-clockwise seen from outside (y down the rows, φ increasing to +x).
            m.indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    // Lip tags from the slit rows.
    for r in 0..rows {
        for j in 0..cols {
            let i = r * cols + j;
            let p = m.positions[i];
            if p.z > 3.0 && p.x.abs() < W0 * 0.98 && (p.y - MOUTH_Y).abs() < 2.6 {
                m.lip_hint[i] = if r <= mouth_row {
                    LipTag::Upper
                } else {
                    LipTag::Lower
                };
            }
        }
    }
    let n = m.positions.len();
    m.normals = vec![Vec3::Z; n];
    m
}
