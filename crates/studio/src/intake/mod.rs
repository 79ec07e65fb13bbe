//! Taking in a character file someone else made (issue 11): one pass that either refuses the
//! file with every reason in words, or gives the head as our mesh, a report of what was found
//! and changed, and a first guess of every landmark the rig uses, each with a confidence.
//!
//! Stages, one file each: `container` (GLB chunks, `data:` buffers only, image headers,
//! extensions), `scene` (accessors, nodes, skins at rest, parts by name), `guess` (up and
//! front, the head of a full body, the landmarks from the surface).

mod accessor;
mod container;
mod guess;
mod height;
mod orient;
mod scene;
pub mod views;

pub use container::image_size;
pub use guess::Guess;
pub use height::{HeightField, View};

/// The scanned head's hand-placed landmarks (one of the sets the mean face is made from, and
/// the scan's own in the cast).
pub(crate) const SCAN_LANDMARKS: &str =
    include_str!("../../../../assets/heads/LeePerrySmith.landmarks.json");

use facerig::{Landmarks, Mesh, Part};
use glam::Vec3;
use serde::Serialize;
use std::path::Path;

/// What a file may be at most.
#[derive(Debug, Clone)]
pub struct Limits {
    /// File size.
    pub max_bytes: u64,
    /// Triangles in the scene.
    pub max_triangles: usize,
    /// Nodes, meshes, buffers, images (each).
    pub max_list: usize,
    /// Mesh primitives reached from the scene.
    pub max_primitives: usize,
    /// Elements of one accessor.
    pub max_elements: usize,
    /// Largest image side.
    pub max_image_side: u32,
    /// Largest image area.
    pub max_image_pixels: u64,
}

impl Limits {
    /// For a file already accepted and stored (taken in again at load): its size was checked
    /// at upload against the limit of the day, which may since have been lowered.
    pub fn stored() -> Self {
        Self {
            max_bytes: u64::MAX,
            ..Self::default()
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_bytes: 64 << 20,
            max_triangles: 500_000,
            max_list: 4096,
            max_primitives: 1024,
            max_elements: 4_000_000,
            max_image_side: 8192,
            max_image_pixels: 8192 * 8192,
        }
    }
}

/// Why a file was refused, in words an admin can act on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Refusal {
    /// Zero bytes.
    #[error("the file is empty")]
    Empty,
    /// Over the size limit.
    #[error("the file is {} MB, over the limit of {} MB", bytes >> 20, limit >> 20)]
    TooLarge {
        /// Its size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// Some other kind of file.
    #[error("this is not a glTF file: it looks like {0}")]
    NotGltf(String),
    /// Cut short.
    #[error("the file is truncated: {0}")]
    Truncated(String),
    /// Lengths that point outside the file.
    #[error("the file's lengths do not add up: {0}")]
    ChunkLies(String),
    /// Malformed JSON or a broken reference.
    #[error("the glTF is malformed: {0}")]
    Json(String),
    /// A reference to another file.
    #[error("the file refers to another file ({0}); uploads must be self-contained: export a .glb, or embed buffers and images as data: URIs")]
    ExternalUri(String),
    /// An extension we do not decode.
    #[error("the file needs {name}: {how}")]
    Extension {
        /// Its name.
        name: String,
        /// What to do.
        how: String,
    },
    /// A picture too big to decode safely.
    #[error("image {index} is {width}×{height}, larger than {side}×{side}; scale textures down (`npx @gltf-transform/cli resize --width 4096 --height 4096 in.glb out.glb`)")]
    ImageTooLarge {
        /// Which image.
        index: usize,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// The limit per side.
        side: u32,
    },
    /// Too many of something.
    #[error("the file has {n} {what}, more than {limit}")]
    TooMany {
        /// What.
        what: &'static str,
        /// How many.
        n: usize,
        /// The limit.
        limit: usize,
    },
    /// Too many triangles.
    #[error("the file has {n} triangles, more than {limit}; simplify it (`npx @gltf-transform/cli simplify --ratio 0.25 in.glb out.glb`)")]
    TooManyTriangles {
        /// How many.
        n: usize,
        /// The limit.
        limit: usize,
    },
    /// Nothing to draw.
    #[error("the file has no triangle mesh in its scene")]
    NoMesh,
    /// A valid file whose geometry is not a face we can rig.
    #[error("this does not look like a face: {0}")]
    NotAFace(String),
}

/// What a part of the file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Skin: the muscles move it.
    Skin,
    /// An eyeball (or iris, sclera).
    Eye,
    /// Teeth.
    Teeth,
    /// Tongue.
    Tongue,
    /// Hair, beards.
    Hair,
    /// Lashes and brows as separate meshes.
    Lashes,
    /// Clothes.
    Clothes,
    /// Hats, glasses and the like.
    Accessory,
}

impl Kind {
    /// Every kind, for the correction form.
    pub const ALL: [Kind; 8] = [
        Kind::Skin,
        Kind::Eye,
        Kind::Teeth,
        Kind::Tongue,
        Kind::Hair,
        Kind::Lashes,
        Kind::Clothes,
        Kind::Accessory,
    ];

    /// The stored spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Skin => "skin",
            Kind::Eye => "eye",
            Kind::Teeth => "teeth",
            Kind::Tongue => "tongue",
            Kind::Hair => "hair",
            Kind::Lashes => "lashes",
            Kind::Clothes => "clothes",
            Kind::Accessory => "accessory",
        }
    }

    /// Parse the stored spelling.
    pub fn parse(s: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// The colour of a part whose material says none (linear RGB).
    pub(crate) fn default_colour(self) -> Vec3 {
        match self {
            Kind::Skin => Vec3::new(0.80, 0.55, 0.43),
            Kind::Eye => Vec3::new(0.85, 0.85, 0.82),
            Kind::Teeth => Vec3::new(0.85, 0.82, 0.72),
            Kind::Tongue => Vec3::new(0.55, 0.18, 0.18),
            Kind::Hair | Kind::Lashes => Vec3::new(0.08, 0.05, 0.03),
            Kind::Clothes => Vec3::new(0.20, 0.25, 0.35),
            Kind::Accessory => Vec3::new(0.3, 0.3, 0.3),
        }
    }

    fn gloss(self) -> f32 {
        match self {
            Kind::Eye => 0.6,
            Kind::Teeth => 0.3,
            Kind::Tongue => 0.25,
            _ => 0.08,
        }
    }
}

/// One primitive of the file as the admin sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartInfo {
    /// Its material, mesh or node name.
    pub name: String,
    /// What it was taken for.
    pub kind: Kind,
    /// Triangles in it.
    pub triangles: usize,
    /// Why (the name that decided, or the geometry).
    pub why: String,
    /// Its vertices in the merged scene.
    #[serde(skip)]
    pub first_vertex: usize,
    /// How many.
    #[serde(skip)]
    pub vertices: usize,
}

/// VRM's licence metadata, shown beside the licence the admin gives.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct VrmMeta {
    /// 0.x or 1.0.
    pub version: String,
    /// Title or name.
    pub title: String,
    /// Authors.
    pub author: String,
    /// Licence name or URL.
    pub licence: String,
    /// Other permissions as given.
    pub notes: Vec<String>,
}

/// Everything the validation found, shown before anything is stored.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// GLB, glTF (embedded), VRM 0.x, VRM 1.0.
    pub format: String,
    /// File size.
    pub bytes: u64,
    /// The exporting tool.
    pub generator: String,
    /// Meshes drawn.
    pub meshes: usize,
    /// Triangles in the file.
    pub triangles_in_file: usize,
    /// Triangles kept (the head).
    pub triangles: usize,
    /// Extensions the file uses.
    pub extensions: Vec<String>,
    /// Skinned meshes (taken in their rest pose).
    pub skinned: bool,
    /// Morph targets (at zero).
    pub morph_targets: usize,
    /// VRM licence metadata.
    pub vrm: Option<VrmMeta>,
    /// The parts.
    pub parts: Vec<PartInfo>,
    /// What was changed (orientation, scale, cropping).
    pub changes: Vec<String>,
    /// What may be wrong but did not refuse the file.
    pub warnings: Vec<String>,
    /// The first guess of each landmark.
    pub guesses: Vec<Guess>,
}

/// A file taken in: the head as our mesh (oriented, model space of spec §0), its landmarks and
/// the report.
pub struct Intake {
    /// The head.
    pub mesh: Mesh,
    /// The landmark guesses as a checked set.
    pub landmarks: Landmarks,
    /// What was found.
    pub report: Report,
}

/// Take in a file from disk.
pub fn inspect_file(path: &Path, limits: &Limits, fix: &Corrections) -> Result<Intake, Refusal> {
    let len = std::fs::metadata(path)
        .map_err(|e| Refusal::Truncated(format!("cannot read the file: {e}")))?
        .len();
    if len > limits.max_bytes {
        return Err(Refusal::TooLarge {
            bytes: len,
            limit: limits.max_bytes,
        });
    }
    let bytes = std::fs::read(path)
        .map_err(|e| Refusal::Truncated(format!("cannot read the file: {e}")))?;
    inspect(&bytes, limits, fix)
}

/// What the admin corrected, applied on every later pass.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Corrections {
    /// Part kind by part index.
    pub kinds: Vec<(usize, Kind)>,
}

impl Corrections {
    /// From the stored JSON `[[part index, "kind"], …]` (anything unreadable is skipped).
    pub fn from_json(s: &str) -> Self {
        let v: Vec<(usize, String)> = serde_json::from_str(s).unwrap_or_default();
        Self {
            kinds: v
                .into_iter()
                .filter_map(|(i, k)| Kind::parse(&k).map(|k| (i, k)))
                .collect(),
        }
    }

    /// The stored JSON.
    pub fn to_json(&self) -> String {
        let v: Vec<(usize, &str)> = self.kinds.iter().map(|(i, k)| (*i, k.as_str())).collect();
        serde_json::to_string(&v).unwrap_or_else(|_| "[]".into())
    }

    /// Set one part's kind (replacing an earlier correction of it).
    pub fn set(&mut self, part: usize, kind: Kind) {
        self.kinds.retain(|(i, _)| *i != part);
        self.kinds.push((part, kind));
    }
}

/// Take in a file's bytes.
pub fn inspect(bytes: &[u8], limits: &Limits, fix: &Corrections) -> Result<Intake, Refusal> {
    let c = container::parse(bytes, limits)?;
    let mut scene = scene::gather(&c, limits)?;
    for &(i, k) in &fix.kinds {
        if let Some(p) = scene.parts.get_mut(i) {
            p.kind = k;
            p.why = "set by an admin".into();
            let range = p.first_vertex..p.first_vertex + p.vertices;
            for v in range {
                scene.kinds[v] = k;
            }
        }
    }
    let triangles_in_file = scene.indices.len() / 3;
    let vrm = vrm_meta(&c.json);
    let mut changes = Vec::new();
    let mut warnings = Vec::new();
    if scene.draco {
        changes.push("its Draco-compressed geometry was decoded".into());
    }
    if scene.greyed {
        changes.push("its skin's material was grey or nearly (no texture: an exporter's default); it was given a skin tone".into());
    }
    let placed = guess::place(&mut scene, &mut changes, &mut warnings)?;
    let mesh = to_mesh(&scene, &placed);
    let landmarks = Landmarks::new(
        "guessed from the surface by facegreet (intake::guess)",
        placed
            .guesses
            .iter()
            .map(|g| (g.name.clone(), g.point))
            .collect(),
    )
    .map_err(|e| Refusal::NotAFace(format!("the landmarks found do not make a face ({e})")))?;
    let format = match &vrm {
        Some(m) => format!("VRM {}", m.version),
        None => c.kind.to_string(),
    };
    let report = Report {
        format,
        bytes: bytes.len() as u64,
        generator: c
            .json
            .pointer("/asset/generator")
            .and_then(|v| v.as_str())
            .unwrap_or("")
            .chars()
            .take(120)
            .collect(),
        meshes: scene.meshes,
        triangles_in_file,
        triangles: mesh.triangle_count(),
        extensions: container::strings(&c.json, "extensionsUsed"),
        skinned: scene.skinned,
        morph_targets: scene.morph_targets,
        vrm,
        parts: scene.parts.clone(),
        changes,
        warnings,
        guesses: placed.guesses,
    };
    Ok(Intake {
        mesh,
        landmarks,
        report,
    })
}

fn vrm_meta(json: &serde_json::Value) -> Option<VrmMeta> {
    let s = |v: Option<&serde_json::Value>| -> String {
        match v {
            Some(serde_json::Value::String(s)) => s.chars().take(200).collect(),
            Some(serde_json::Value::Array(a)) => a
                .iter()
                .filter_map(|x| x.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            _ => String::new(),
        }
    };
    if let Some(m) = json.pointer("/extensions/VRMC_vrm/meta") {
        let mut notes = Vec::new();
        for k in [
            "avatarPermission",
            "commercialUsage",
            "creditNotation",
            "allowRedistribution",
            "modification",
        ] {
            if let Some(v) = m.get(k) {
                notes.push(format!("{k}: {v}"));
            }
        }
        return Some(VrmMeta {
            version: "1.0".into(),
            title: s(m.get("name")),
            author: s(m.get("authors")),
            licence: s(m.get("licenseUrl")),
            notes,
        });
    }
    let m = json.pointer("/extensions/VRM/meta")?;
    let mut notes = Vec::new();
    for k in [
        "allowedUserName",
        "violentUssageName",
        "sexualUssageName",
        "commercialUssageName",
    ] {
        if let Some(v) = m.get(k).and_then(|v| v.as_str()) {
            notes.push(format!("{k}: {v}"));
        }
    }
    let mut licence = s(m.get("licenseName"));
    let other = s(m.get("otherLicenseUrl"));
    if !other.is_empty() {
        licence = format!("{licence} ({other})");
    }
    Some(VrmMeta {
        version: "0.x".into(),
        title: s(m.get("title")),
        author: s(m.get("author")),
        licence,
        notes,
    })
}

/// The scene as our mesh: parts mapped (eyes by side, teeth by jaw), skin colour kept.
fn to_mesh(s: &scene::Scene, placed: &guess::Placed) -> Mesh {
    let mouth_y = placed.mouth_y;
    let mid = placed.midline_x;
    let parts: Vec<Part> = s
        .kinds
        .iter()
        .zip(&s.positions)
        .map(|(k, p)| match k {
            Kind::Skin => Part::Skin,
            Kind::Eye if p.x >= mid => Part::EyeL,
            Kind::Eye => Part::EyeR,
            Kind::Teeth if p.y >= mouth_y => Part::TeethUpper,
            Kind::Teeth => Part::TeethLower,
            Kind::Tongue => Part::Tongue,
            _ => Part::Accessory,
        })
        .collect();
    let mut m = Mesh {
        positions: s.positions.clone(),
        normals: vec![Vec3::Z; s.positions.len()],
        colors: s.colors.clone(),
        gloss: s.kinds.iter().map(|k| k.gloss()).collect(),
        indices: s.indices.clone(),
        parts,
        lip_hint: Vec::new(),
        lid_hint: if s.lid.iter().any(|&w| w != 0.0) && s.lid.len() == s.positions.len() {
            s.lid.clone()
        } else {
            Vec::new()
        },
        jaw_hint: if s.jaw.iter().any(|&w| w != 0.0) && s.jaw.len() == s.positions.len() {
            s.jaw.clone()
        } else {
            Vec::new()
        },
    };
    m.recompute_normals();
    m
}

#[cfg(test)]
mod tests;
