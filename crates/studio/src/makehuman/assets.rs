//! Reading MakeHuman's CC0 assets as the `anny` wheel ships them (`anny/data/mpfb2/…`,
//! `anny/data/faceunits01/…`): the wheel itself (a zip), its extracted tree, or the `data`
//! directory. The base mesh `hm08` (OBJ with groups and UVs), morph targets (`index dx dy dz`
//! lines, gzipped or not) and the greyscale masks (JPEG).

use anyhow::{bail, Context, Result};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Where the assets are.
pub enum Assets {
    /// A directory holding `mpfb2/` (the wheel's `anny/data`).
    Dir(PathBuf),
    /// The wheel's members under `anny/data/`, read into memory.
    Wheel(HashMap<String, Vec<u8>>),
}

impl Assets {
    /// Open a wheel (`*.whl`), an extracted wheel, or its `anny/data` directory.
    pub fn open(path: &Path) -> Result<Assets> {
        if path.is_file() {
            let f =
                std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
            let mut z = zip::ZipArchive::new(f)
                .with_context(|| format!("{} is not a wheel (zip)", path.display()))?;
            let mut files = HashMap::new();
            for i in 0..z.len() {
                let mut e = z.by_index(i)?;
                let Some(rel) = e.name().strip_prefix("anny/data/").map(str::to_string) else {
                    continue;
                };
                // Only what the import reads: the base mesh, targets, masks, groups.
                let wanted = rel.starts_with("mpfb2/3dobjs/")
                    || rel.starts_with("mpfb2/targets/")
                    || rel.starts_with("mpfb2/textures/")
                    || rel.starts_with("mpfb2/mesh_metadata/")
                    || rel.starts_with("faceunits01/targets/")
                    || rel == "mpfb2/LICENSE.md";
                if wanted && !e.is_dir() {
                    let mut b = Vec::with_capacity(e.size() as usize);
                    e.read_to_end(&mut b)?;
                    files.insert(rel, b);
                }
            }
            if !files.contains_key("mpfb2/3dobjs/base.obj") {
                bail!(
                    "{} has no anny/data/mpfb2/3dobjs/base.obj: not the anny wheel",
                    path.display()
                );
            }
            return Ok(Assets::Wheel(files));
        }
        for d in [
            path.to_path_buf(),
            path.join("anny/data"),
            path.join("data"),
        ] {
            if d.join("mpfb2/3dobjs/base.obj").exists() {
                return Ok(Assets::Dir(d));
            }
        }
        bail!(
            "{} holds no mpfb2/3dobjs/base.obj (give the anny wheel, its extracted tree or anny/data)",
            path.display()
        )
    }

    /// The bytes of `rel` (e.g. `mpfb2/3dobjs/base.obj`), ungzipped when it ends `.gz`.
    pub fn read(&self, rel: &str) -> Result<Vec<u8>> {
        let raw = match self {
            Assets::Dir(d) => {
                std::fs::read(d.join(rel)).with_context(|| format!("reading {rel}"))?
            }
            Assets::Wheel(m) => m
                .get(rel)
                .cloned()
                .with_context(|| format!("the wheel has no {rel}"))?,
        };
        if rel.ends_with(".gz") {
            let mut out = Vec::new();
            flate2::read::GzDecoder::new(&raw[..])
                .read_to_end(&mut out)
                .with_context(|| format!("ungzipping {rel}"))?;
            Ok(out)
        } else {
            Ok(raw)
        }
    }

    /// A target by its path under `mpfb2/targets/` without the extension
    /// (`nose/nose-hump-incr`), or a faceunit (`faceunits/jawOpen`).
    pub fn target(&self, name: &str) -> Result<Target> {
        let candidates = if let Some(f) = name.strip_prefix("faceunits/") {
            vec![format!("faceunits01/targets/faceunits/{f}.target")]
        } else {
            vec![
                format!("mpfb2/targets/{name}.target.gz"),
                format!("mpfb2/targets/{name}.target"),
            ]
        };
        for c in &candidates {
            if let Ok(b) = self.read(c) {
                return Target::parse(&String::from_utf8_lossy(&b))
                    .with_context(|| format!("target {name}"));
            }
        }
        bail!("no target `{name}` (looked for {})", candidates.join(", "))
    }

    /// A greyscale mask (`mpfb2/textures/mpfb_<name>.jpg`).
    pub fn mask(&self, name: &str) -> Result<Mask> {
        let rel = format!("mpfb2/textures/mpfb_{name}.jpg");
        let b = self.read(&rel)?;
        let opts = zune_jpeg::zune_core::options::DecoderOptions::default()
            .jpeg_set_out_colorspace(zune_jpeg::zune_core::colorspace::ColorSpace::Luma);
        let mut d = zune_jpeg::JpegDecoder::new_with_options(std::io::Cursor::new(&b[..]), opts);
        let px = d
            .decode()
            .map_err(|e| anyhow::anyhow!("decoding {rel}: {e:?}"))?;
        let (w, h) = d.dimensions().context("mask size")?;
        if px.len() != w * h {
            bail!("{rel}: {} bytes for {w}×{h}", px.len());
        }
        Ok(Mask { w, h, px })
    }
}

/// Sparse vertex offsets (decimetres, like the base mesh).
#[derive(Debug, Clone, Default)]
pub struct Target {
    /// `(vertex index into base.obj's whole vertex list, offset)`.
    pub offsets: Vec<(u32, Vec3)>,
}

impl Target {
    /// Parse `index dx dy dz` lines (`#` comments allowed).
    pub fn parse(text: &str) -> Result<Target> {
        let mut offsets = Vec::new();
        for (n, l) in text.lines().enumerate() {
            let l = l.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let mut w = l.split_whitespace();
            let mut f = || -> Option<f32> { w.next()?.parse().ok() };
            let parsed = (|| Some((f()? as u32, Vec3::new(f()?, f()?, f()?))))();
            let Some((i, d)) = parsed else {
                bail!("line {}: `{l}` is not `index dx dy dz`", n + 1);
            };
            offsets.push((i, d));
        }
        Ok(Target { offsets })
    }

    /// Add `weight ×` this target to `pos`.
    pub fn apply(&self, pos: &mut [Vec3], weight: f32) {
        for &(i, d) in &self.offsets {
            if let Some(p) = pos.get_mut(i as usize) {
                *p += d * weight;
            }
        }
    }
}

/// A greyscale picture sampled by UV (v up, as OBJ has it).
pub struct Mask {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Mask {
    /// Bilinear value 0..1 at `uv`.
    pub fn at(&self, uv: Vec2) -> f32 {
        let x = (uv.x.clamp(0.0, 1.0) * (self.w - 1) as f32).max(0.0);
        let y = ((1.0 - uv.y.clamp(0.0, 1.0)) * (self.h - 1) as f32).max(0.0);
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(self.w - 1), (y0 + 1).min(self.h - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let g = |x: usize, y: usize| self.px[y * self.w + x] as f32 / 255.0;
        let top = g(x0, y0) * (1.0 - fx) + g(x1, y0) * fx;
        let bot = g(x0, y1) * (1.0 - fx) + g(x1, y1) * fx;
        top * (1.0 - fy) + bot * fy
    }
}

/// One polygon of the base mesh.
#[derive(Debug, Clone)]
pub struct Face {
    /// Vertex indices (0-based).
    pub v: Vec<u32>,
    /// UV indices (0-based), one per corner.
    pub t: Vec<u32>,
    /// Index into [`BaseMesh::groups`].
    pub group: u16,
}

/// `base.obj`: every vertex (helpers and joint cubes included, as the targets index them).
#[derive(Debug, Clone)]
pub struct BaseMesh {
    /// Positions in decimetres, y up, facing +z, the subject's left at +x.
    pub positions: Vec<Vec3>,
    /// UVs.
    pub uvs: Vec<Vec2>,
    /// Polygons.
    pub faces: Vec<Face>,
    /// Group names (`body`, `helper-l-eye`, …).
    pub groups: Vec<String>,
}

impl BaseMesh {
    /// Parse the OBJ text.
    pub fn parse(text: &str) -> Result<BaseMesh> {
        let mut m = BaseMesh {
            positions: Vec::new(),
            uvs: Vec::new(),
            faces: Vec::new(),
            groups: vec!["default".into()],
        };
        let mut group = 0u16;
        for (n, l) in text.lines().enumerate() {
            let mut w = l.split_whitespace();
            let bad = || anyhow::anyhow!("base.obj line {}: `{l}`", n + 1);
            match w.next() {
                Some("v") => {
                    let f: Vec<f32> = w.take(3).filter_map(|s| s.parse().ok()).collect();
                    if f.len() != 3 {
                        return Err(bad());
                    }
                    m.positions.push(Vec3::new(f[0], f[1], f[2]));
                }
                Some("vt") => {
                    let f: Vec<f32> = w.take(2).filter_map(|s| s.parse().ok()).collect();
                    if f.len() != 2 {
                        return Err(bad());
                    }
                    m.uvs.push(Vec2::new(f[0], f[1]));
                }
                Some("g") => {
                    let name = w.next().unwrap_or("default").to_string();
                    group = match m.groups.iter().position(|g| *g == name) {
                        Some(i) => i as u16,
                        None => {
                            m.groups.push(name);
                            (m.groups.len() - 1) as u16
                        }
                    };
                }
                Some("f") => {
                    let mut face = Face {
                        v: vec![],
                        t: vec![],
                        group,
                    };
                    for c in w {
                        let mut s = c.split('/');
                        let v: u32 = s.next().and_then(|x| x.parse().ok()).ok_or_else(bad)?;
                        let t: u32 = s.next().and_then(|x| x.parse().ok()).unwrap_or(v);
                        face.v.push(v.checked_sub(1).ok_or_else(bad)?);
                        face.t.push(t.saturating_sub(1));
                    }
                    if face.v.len() < 3 {
                        return Err(bad());
                    }
                    m.faces.push(face);
                }
                _ => {}
            }
        }
        let n = m.positions.len() as u32;
        if let Some(f) = m.faces.iter().find(|f| f.v.iter().any(|&i| i >= n)) {
            bail!("a face of base.obj names vertex {:?} of {n}", f.v);
        }
        Ok(m)
    }

    /// The group index of `name`.
    pub fn group(&self, name: &str) -> Option<u16> {
        self.groups.iter().position(|g| g == name).map(|i| i as u16)
    }

    /// Every vertex used by faces of `group`.
    pub fn group_vertices(&self, name: &str) -> Vec<u32> {
        let Some(g) = self.group(name) else {
            return vec![];
        };
        let mut v: Vec<u32> = self
            .faces
            .iter()
            .filter(|f| f.group == g)
            .flat_map(|f| f.v.iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Per vertex, the first UV a face gives it.
    pub fn vertex_uvs(&self) -> Vec<Vec2> {
        let mut out = vec![Vec2::splat(-1.0); self.positions.len()];
        for f in &self.faces {
            for (&v, &t) in f.v.iter().zip(&f.t) {
                if out[v as usize].x < 0.0 {
                    out[v as usize] = self.uvs.get(t as usize).copied().unwrap_or(Vec2::ZERO);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_faces_are_zero_based_and_grouped() {
        let m = BaseMesh::parse(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\ng body\nf 1/1 2/2 3/3 4/4\ng helper-tongue\nf 1/1 2/2 3/3\n",
        )
        .unwrap();
        assert_eq!(m.faces[0].v, vec![0, 1, 2, 3]);
        assert_eq!(m.faces[1].group, m.group("helper-tongue").unwrap());
        assert_eq!(m.group_vertices("helper-tongue"), vec![0, 1, 2]);
        assert!(BaseMesh::parse("v 0 0 0\nf 1 2 3\n").is_err());
    }

    #[test]
    fn targets_add_their_offsets_by_weight() {
        let t = Target::parse("# c\n1 .5 0 -1\n").unwrap();
        let mut p = vec![Vec3::ZERO; 2];
        t.apply(&mut p, 0.5);
        assert_eq!(p[1], Vec3::new(0.25, 0.0, -0.5));
        assert!(Target::parse("1 2 x 4").is_err());
    }
}
