//! Where heads come from: the human cast (MakeHuman, `assets/cast`), the generated heads, and
//! the scanned head from the shared test data.

use anyhow::{bail, Context};
use facerig::characters;
use facerig::{Expression, ExpressionSpec, FacePose, Landmarks, Mesh, Part, Rig};
use glam::Vec3;
use std::path::PathBuf;
use std::sync::OnceLock;

/// A head ready to animate.
pub struct Head {
    /// Id used on the command line.
    pub id: String,
    /// Display name.
    pub name: String,
    /// The mesh at rest.
    pub mesh: Mesh,
    /// Its landmarks.
    pub landmarks: Landmarks,
    /// The rig placed on it.
    pub rig: Rig,
    /// The levels of detail, built when first asked for.
    lods: [OnceLock<Lod>; LOD_LEVELS.len()],
}

/// A level of detail as the renderer takes it: only the vertices it draws, compacted.
#[derive(Debug, Clone, PartialEq)]
pub struct Lod {
    /// The full-mesh vertex behind each vertex here (empty: the full mesh itself).
    pub vertices: Vec<u32>,
    /// Triangles over the vertices here.
    pub indices: Vec<u32>,
    /// Albedo per vertex here.
    pub colors: Vec<Vec3>,
    /// Gloss per vertex here.
    pub gloss: Vec<f32>,
    /// The full mesh's triangles that touch a kept vertex: the normals drawn are those of the
    /// full surface, and only these triangles contribute to them.
    pub normal_indices: Vec<u32>,
    /// Per vertex here: a part usually hidden behind the skin and lids (eyeballs, teeth,
    /// tongue, the mouth's inside), which the renderer draws last and skips where hidden.
    pub late: Vec<bool>,
}

/// Whether vertex `i` is on a part mostly hidden behind the others.
fn late(mesh: &Mesh, i: usize) -> bool {
    mesh.parts.get(i).is_some_and(|p| {
        matches!(
            p,
            Part::EyeL
                | Part::EyeR
                | Part::TeethUpper
                | Part::TeethLower
                | Part::Tongue
                | Part::Mouth
        )
    })
}

impl Lod {
    /// All of `mesh`.
    pub fn full(mesh: &Mesh) -> Self {
        Self {
            vertices: Vec::new(),
            indices: mesh.indices.clone(),
            colors: mesh.colors.clone(),
            gloss: mesh.gloss.clone(),
            normal_indices: mesh.indices.clone(),
            late: (0..mesh.positions.len()).map(|i| late(mesh, i)).collect(),
        }
    }

    /// Compact `indices` (over the full mesh's vertices) into a level.
    fn compact(mesh: &Mesh, indices: &[u32]) -> Self {
        let mut slot = vec![u32::MAX; mesh.positions.len()];
        let mut vertices = Vec::new();
        let indices = indices
            .iter()
            .map(|&i| {
                let s = &mut slot[i as usize];
                if *s == u32::MAX {
                    *s = vertices.len() as u32;
                    vertices.push(i);
                }
                *s
            })
            .collect();
        let normal_indices = mesh
            .indices
            .chunks_exact(3)
            .filter(|t| t.iter().any(|&i| slot[i as usize] != u32::MAX))
            .flatten()
            .copied()
            .collect();
        Self {
            colors: vertices.iter().map(|&i| mesh.colors[i as usize]).collect(),
            gloss: vertices.iter().map(|&i| mesh.gloss[i as usize]).collect(),
            late: vertices.iter().map(|&i| late(mesh, i as usize)).collect(),
            vertices,
            indices,
            normal_indices,
        }
    }

    /// Whether this is the full mesh (no gathering needed).
    pub fn is_full(&self) -> bool {
        self.vertices.is_empty()
    }
}

/// Levels of detail: (pictures at least this many pixels tall, triangles to draw at most).
/// A budget, not a share, so a head that is already light (the 17.7k-triangle scan) keeps more
/// of itself than the 38k-triangle cast. Chosen so a visible triangle covers ~10 pixels at each
/// size (30 % and 15 % of the cast); measured in BENCHMARKS.md ("Levels of detail").
const LOD_LEVELS: [(usize, usize); 3] = [(720, usize::MAX), (400, LOD_PC), (0, LOD_SMALL)];
const LOD_PC: usize = 11_500;
const LOD_SMALL: usize = 5_750;

impl Head {
    /// What to draw for a `height`-pixel-tall picture: the full mesh for large pictures, a
    /// simplified one over a subset of its vertices for smaller ones.
    pub fn lod_for(&self, height: usize) -> &Lod {
        let level = LOD_LEVELS
            .iter()
            .position(|(h, _)| height >= *h)
            .unwrap_or(LOD_LEVELS.len() - 1);
        self.lods[level].get_or_init(|| {
            let target = LOD_LEVELS[level].1;
            if target >= self.mesh.triangle_count() {
                return Lod::full(&self.mesh);
            }
            let posed = self.extreme_poses();
            match facerig::lod::simplify(&self.mesh, &posed, target) {
                Ok(ix) => Lod::compact(&self.mesh, &ix),
                Err(_) => Lod::full(&self.mesh),
            }
        })
    }

    /// The mesh in the six expressions, with the jaw open and with the eyes shut: the
    /// simplifier keeps what moves differently.
    fn extreme_poses(&self) -> Vec<Vec<Vec3>> {
        let mut poses: Vec<FacePose> = Expression::ALL
            .iter()
            .filter(|e| **e != Expression::Neutral)
            .map(|&e| {
                FacePose::expression(ExpressionSpec {
                    expression: e,
                    intensity: 1.0,
                })
            })
            .collect();
        poses.push(FacePose {
            jaw: 1.0,
            ..FacePose::default()
        });
        poses.push(FacePose {
            blink: 1.0,
            ..FacePose::default()
        });
        poses.truncate(facerig::lod::MAX_POSES);
        let mut disp = Vec::new();
        poses
            .iter()
            .map(|p| {
                let mut out = Vec::new();
                self.rig.deform(p, &mut disp, &mut out);
                out
            })
            .collect()
    }
}

/// The scanned head's id.
pub const SCAN_ID: &str = "lee";

macro_rules! human {
    ($id:literal, $name:literal) => {
        (
            $id,
            $name,
            include_bytes!(concat!("../../../assets/cast/", $id, ".glb")).as_slice(),
            include_str!(concat!("../../../assets/cast/", $id, ".landmarks.json")),
        )
    };
}

/// The human cast (issue 12): (id, name, GLB, landmarks), built from MakeHuman's CC0 assets by
/// `facegreet cast import-makehuman` (see `assets/cast/NOTICE.md`) and taken in like an upload.
pub const HUMANS: [(&str, &str, &[u8], &str); 6] = [
    human!("amara", "Amara"),
    human!("kenji", "Kenji"),
    human!("rosa", "Rosa"),
    human!("kwame", "Kwame"),
    human!("lin", "Lin"),
    human!("walter", "Walter"),
];

/// One of the human cast: its name, mesh (through the intake, as an upload would be) and
/// landmarks (the hm08 vertices').
fn human(id: &str) -> Option<anyhow::Result<(String, Mesh, Landmarks)>> {
    let (_, name, glb, lm) = HUMANS.iter().find(|h| h.0 == id)?;
    Some((|| {
        let i = crate::intake::inspect(glb, &crate::intake::Limits::stored(), &Default::default())
            .map_err(|e| anyhow::anyhow!("the built-in head `{id}` was refused: {e}"))?;
        Ok((name.to_string(), i.mesh, Landmarks::from_json(lm)?))
    })())
}
use crate::intake::SCAN_LANDMARKS;

/// Where `shared/testdata` is: `$FACEGREET_TESTDATA`, or `../shared/testdata` from the
/// working directory or from the source tree.
pub fn testdata_dir() -> Option<PathBuf> {
    let mut c = Vec::new();
    if let Ok(p) = std::env::var("FACEGREET_TESTDATA") {
        c.push(PathBuf::from(p));
    }
    c.push(PathBuf::from("../shared/testdata"));
    c.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata"));
    c.into_iter()
        .find(|p| p.join("heads/LeePerrySmith.glb").exists())
}

/// A performer clip of the shared test data (`video/<name>`), if it is here. When it is not,
/// the caller skips with a message, unless `FACEGREET_REQUIRE_TESTDATA` is set (CI), when its
/// absence is a failure.
pub fn test_clip(name: &str) -> Option<PathBuf> {
    let found = testdata_dir()
        .map(|d| d.join("video").join(name))
        .filter(|p| p.exists());
    if found.is_none() {
        assert!(
            std::env::var_os("FACEGREET_REQUIRE_TESTDATA").is_none(),
            "../shared/testdata/video/{name} is required (FACEGREET_REQUIRE_TESTDATA is set)"
        );
        eprintln!("SKIPPED: ../shared/testdata/video/{name} is not beside the checkout");
    }
    found
}

/// (id, display name) of every head available here.
pub fn list() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = HUMANS
        .iter()
        .map(|h| (h.0.to_string(), h.1.to_string()))
        .chain(
            characters::cast()
                .iter()
                .map(|c| (c.id.to_string(), c.name.to_string())),
        )
        .collect();
    if testdata_dir().is_some() {
        v.push((
            SCAN_ID.into(),
            "Lee (scanned head, CC-BY 3.0 Lee Perry-Smith)".into(),
        ));
    }
    v
}

/// Just the mesh and landmarks (no rig), for listing and export.
pub fn load_mesh(id: &str) -> anyhow::Result<(String, Mesh, Landmarks)> {
    if let Some(h) = human(id) {
        return h;
    }
    if let Some(spec) = characters::find(id) {
        let c = characters::generate(&spec);
        return Ok((spec.name.to_string(), c.mesh, c.landmarks));
    }
    if id == SCAN_ID {
        let dir = testdata_dir().context(
            "the scanned head needs ../shared/testdata/heads/LeePerrySmith.glb (or set FACEGREET_TESTDATA)",
        )?;
        let skin = Vec3::new(0.80, 0.55, 0.43);
        let mesh = crate::gltf_io::import(&dir.join("heads/LeePerrySmith.glb"), skin)?;
        let lm = Landmarks::from_json(SCAN_LANDMARKS)?;
        return Ok(("Lee".into(), mesh, lm));
    }
    let ids: Vec<String> = list().into_iter().map(|(i, _)| i).collect();
    bail!("unknown character `{id}`; available: {}", ids.join(", "))
}

/// Load a head and place its rig.
pub fn load(id: &str) -> anyhow::Result<Head> {
    let (name, mesh, landmarks) = load_mesh(id)?;
    place(id, name, mesh, landmarks)
}

/// Where a head's mesh comes from.
#[derive(Debug, Clone, Copy)]
pub enum HeadFile<'a> {
    /// One of the built-in generators (`ada`, `kofi`, `mei`).
    Builtin(&'a str),
    /// A GLB file.
    Glb(&'a std::path::Path),
    /// An uploaded file, taken in again (orientation, scale, parts: deterministic), with the
    /// part corrections (JSON) an admin made.
    Upload(&'a std::path::Path, &'a str),
}

/// Load a character's head from where it points: a built-in generator (with its own landmarks
/// unless others are given) or a GLB file (whose landmarks must be given).
pub fn load_source(
    id: &str,
    source: HeadFile<'_>,
    landmarks: Option<&str>,
) -> anyhow::Result<Head> {
    let given = landmarks
        .map(Landmarks::from_json)
        .transpose()
        .with_context(|| format!("the landmarks of `{id}`"))?;
    let (name, mesh, own) = match source {
        HeadFile::Builtin(gen) if HUMANS.iter().any(|h| h.0 == gen) => {
            let (name, mesh, lm) = human(gen).context("a human of the cast")??;
            (name, mesh, Some(lm))
        }
        HeadFile::Builtin(gen) => {
            let spec = characters::find(gen)
                .with_context(|| format!("`{id}` points at an unknown built-in head `{gen}`"))?;
            let c = characters::generate(&spec);
            (spec.name.to_string(), c.mesh, Some(c.landmarks))
        }
        HeadFile::Glb(path) => {
            let skin = Vec3::new(0.80, 0.55, 0.43);
            let mesh = crate::gltf_io::import(path, skin)
                .with_context(|| format!("the head of `{id}`"))?;
            (id.to_string(), mesh, None)
        }
        HeadFile::Upload(path, fix) => {
            let fix = crate::intake::Corrections::from_json(fix);
            let i = crate::intake::inspect_file(path, &crate::intake::Limits::stored(), &fix)
                .with_context(|| format!("the uploaded head of `{id}`"))?;
            (id.to_string(), i.mesh, Some(i.landmarks))
        }
    };
    let landmarks = given
        .or(own)
        .with_context(|| format!("`{id}` has a stored head but no landmarks"))?;
    place(id, name, mesh, landmarks)
}

/// A head from a mesh of one's own (a built-in one repainted, say): the rig is placed on it.
pub fn from_mesh(id: &str, name: &str, mesh: Mesh, landmarks: Landmarks) -> anyhow::Result<Head> {
    place(id, name.to_string(), mesh, landmarks)
}

fn place(id: &str, name: String, mut mesh: Mesh, landmarks: Landmarks) -> anyhow::Result<Head> {
    // A head that comes without a mouth's inside (a scan, most uploads) gets one, or its
    // vowels could only stretch its lips.
    facerig::inside::add_mouth_inside(&mut mesh, &landmarks);
    let rig =
        Rig::build(&mesh, &landmarks).with_context(|| format!("placing the rig on `{id}`"))?;
    // Colour only: the rig reads none of it.
    rig.mouth.shade_cavity(&mut mesh);
    Ok(Head {
        id: id.to_string(),
        name,
        mesh,
        landmarks,
        rig,
        lods: Default::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage::{HeadMotion, Studio};

    fn psnr(a: &[u8], b: &[u8]) -> f64 {
        let se: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
            .sum();
        10.0 * (255.0f64.powi(2) / (se / a.len() as f64).max(1e-12)).log10()
    }

    /// The level drawn at each movie size looks like the full mesh (measured on the frame) and
    /// keeps the budget it is chosen for.
    #[test]
    fn levels_of_detail_look_like_the_full_mesh() {
        let head = load("ada").expect("ada loads");
        let full = Lod::full(&head.mesh);
        for (w, h, want, min_db) in [(640, 480, LOD_PC, 38.0), (320, 240, LOD_SMALL, 33.0)] {
            let lod = head.lod_for(h);
            let tris = lod.indices.len() / 3;
            assert!(
                tris <= want + want / 20,
                "{tris} triangles at {h} px for {want}"
            );
            assert!(lod.vertices.len() < head.mesh.positions.len() / 2);
            for e in [Expression::Neutral, Expression::Surprise] {
                let pose = FacePose::expression(ExpressionSpec {
                    expression: e,
                    intensity: 1.0,
                });
                let motion = HeadMotion::default();
                let mut a = Studio::new(&head, w, h, 4, 1).expect("studio");
                let mut b = Studio::new(&head, w, h, 4, 1)
                    .expect("studio")
                    .with_lod(&full);
                let (fa, fb) = (a.still(&pose, motion), b.still(&pose, motion));
                let (fa, fb) = (fa.expect("draws"), fb.expect("draws"));
                let db = psnr(&fa.rgba, &fb.rgba);
                eprintln!("{e:?} at {w}x{h}: {db:.1} dB, {tris} triangles");
                assert!(db >= min_db, "{e:?} at {w}x{h}: {db:.1} dB");
            }
        }
    }
}
