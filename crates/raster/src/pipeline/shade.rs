//! Shading: perspective-correct attributes, Lambert, and studio lighting 8 lanes at a time.

use super::*;

impl Ctx<'_> {
    /// Perspective-correct attributes at screen barycentrics `b`: normal (not normalised),
    /// world position, textured albedo, gloss.
    #[inline]
    pub(super) fn interp(&self, t: &Tri, ti: usize, b: [f32; 3]) -> (Vec3A, Vec3A, Vec3A, f32) {
        let p = [b[0] * t.inv_w[0], b[1] * t.inv_w[1], b[2] * t.inv_w[2]];
        let s = 1.0 / (p[0] + p[1] + p[2]);
        let p = [p[0] * s, p[1] * s, p[2] * s];
        let va = &self.vary[t.v[0] as usize];
        let vb = &self.vary[t.v[1] as usize];
        let vc = &self.vary[t.v[2] as usize];
        let n = va.normal * p[0] + vb.normal * p[1] + vc.normal * p[2];
        let pos = va.pos * p[0] + vb.pos * p[1] + vc.pos * p[2];
        let mut albedo = va.color * p[0] + vb.color * p[1] + vc.color * p[2];
        if let Some(Some(tex)) = self.tex_of.get(ti) {
            let uv = va.uv * p[0] + vb.uv * p[1] + vc.uv * p[2];
            albedo *= Vec3A::from(tex.sample(uv));
        }
        let gloss = va.gloss * p[0] + vb.gloss * p[1] + vc.gloss * p[2];
        (n, pos, albedo, gloss)
    }

    /// The per-vertex lit colour at screen barycentrics `b`. Affine, not perspective-correct:
    /// a face triangle spans ~1 % of the head's distance in depth, so the difference is far
    /// below one level, and it saves a division per pixel.
    #[inline]
    pub(super) fn lit_at(&self, t: &Tri, b: [f32; 3]) -> Vec3A {
        let [va, vb, vc] = t.v.map(|i| self.vlit[i as usize]);
        va * b[0] + vb * b[1] + vc * b[2]
    }

    /// Ambient + Lambert at screen barycentrics `b` (studio lights go through [`Ctx::shade8`]).
    pub(super) fn shade_lambert(&self, t: &Tri, ti: usize, b: [f32; 3]) -> Vec3 {
        let (n, _, albedo, _) = self.interp(t, ti, b);
        (albedo * (self.ambient + unit(n).dot(self.dir).max(0.0))).into()
    }
}

/// Lane `k` of a [`light8`] input: normal (any length), surface → eye, albedo, gloss.
#[inline]
pub(super) fn pack(a: &mut [[f32; 8]; 10], k: usize, n: Vec3A, v: Vec3A, alb: Vec3A, gloss: f32) {
    let vals = [n.x, n.y, n.z, v.x, v.y, v.z, alb.x, alb.y, alb.z, gloss];
    for (q, val) in vals.into_iter().enumerate() {
        a[q][k] = val;
    }
}

/// Studio lighting of 8 surface points at once (see [`pack`] for the layout).
pub(super) fn light8(l: &LightsA, a: &[[f32; 8]; 10]) -> [Vec3; 8] {
    use wide::f32x8;
    let f = |q: usize| f32x8::from(a[q]);

    let sp = |x: f32| f32x8::splat(x);
    let zero = sp(0.0);
    // Normalise (zero-safe: a zero vector stays zero).
    let unit = |x: f32x8, y: f32x8, z: f32x8| {
        let l2 = x * x + y * y + z * z;
        let inv = sp(1.0) / l2.max(sp(1e-30)).sqrt();
        (x * inv, y * inv, z * inv)
    };
    let (nx, ny, nz) = unit(f(0), f(1), f(2));
    let (vx, vy, vz) = unit(f(3), f(4), f(5));
    // A normal facing away from the eye is bent back to the silhouette (as in `shade`).
    let ndv = nx * vx + ny * vy + nz * vz;
    let bend = ndv.min(zero);
    let (nx, ny, nz) = unit(nx - vx * bend, ny - vy * bend, nz - vz * bend);
    let dot = |d: Vec3A| nx * sp(d.x) + ny * sp(d.y) + nz * sp(d.z);
    let wrap = |ndl: f32x8| ((ndl + sp(0.25)) * sp(0.8)).max(zero);
    let hemi_t = sp(0.5) + sp(0.5) * ny;
    let kd = wrap(dot(l.key_dir));
    let fd = wrap(dot(l.fill_dir));
    let fr = sp(1.0) - (nx * vx + ny * vy + nz * vz).max(zero);
    let fres = fr * fr * fr;
    let rim = (dot(l.rim_dir).max(zero) * sp(0.6) + fres * sp(0.5)) * sp(0.5);
    let gloss = f(9);
    let ex = sp(16.0) + sp(112.0) * gloss;
    let lobe = |hx: f32x8, hy: f32x8, hz: f32x8| {
        let (hx, hy, hz) = unit(hx, hy, hz);
        let ndh = (nx * hx + ny * hy + nz * hz).max(sp(1e-6));
        (ex * ndh.ln() * sp(std::f32::consts::LOG2_E))
            .max(sp(-126.0))
            .exp2()
    };
    let spec = lobe(
        sp(l.key_dir.x) + vx,
        sp(l.key_dir.y) + vy,
        sp(l.key_dir.z) + vz,
    ) * (sp(0.06) + sp(0.5) * gloss * gloss);
    // The fill's highlight only shows on glossy parts (lips, eyes).
    let g2 = (gloss - sp(0.25)).max(zero) / (gloss - sp(0.25)).abs().max(sp(1e-9));
    let spec2 = lobe(
        sp(l.fill_dir.x) + vx,
        sp(l.fill_dir.y) + vy,
        sp(l.fill_dir.z) + vz,
    ) * sp(0.2)
        * gloss
        * gloss
        * g2;
    let has_gloss = gloss.max(zero) / gloss.abs().max(sp(1e-9));
    let chan = |c: usize| -> [f32; 8] {
        let pick = |v: Vec3A| match c {
            0 => v.x,
            1 => v.y,
            _ => v.z,
        };
        let diffuse = sp(pick(l.ground))
            + (sp(pick(l.sky)) - sp(pick(l.ground))) * hemi_t
            + sp(pick(l.key)) * kd
            + sp(pick(l.fill)) * fd
            + sp(pick(l.rim)) * rim;
        let col =
            f(6 + c) * diffuse + (sp(pick(l.key)) * spec + sp(pick(l.fill)) * spec2) * has_gloss;
        col.to_array()
    };
    let (r, g, b) = (chan(0), chan(1), chan(2));
    std::array::from_fn(|k| Vec3::new(r[k], g[k], b[k]))
}

/// Studio lights in SIMD layout.
pub(super) struct LightsA {
    pub(super) key: Vec3A,
    pub(super) key_dir: Vec3A,
    pub(super) fill: Vec3A,
    pub(super) fill_dir: Vec3A,
    pub(super) rim: Vec3A,
    pub(super) rim_dir: Vec3A,
    pub(super) sky: Vec3A,
    pub(super) ground: Vec3A,
}

impl From<&Lights> for LightsA {
    fn from(l: &Lights) -> Self {
        Self {
            key: l.key.color.into(),
            key_dir: l.key.dir.into(),
            fill: l.fill.color.into(),
            fill_dir: l.fill.dir.into(),
            rim: l.rim.color.into(),
            rim_dir: l.rim.dir.into(),
            sky: l.sky.into(),
            ground: l.ground.into(),
        }
    }
}
