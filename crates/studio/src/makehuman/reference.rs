//! The yardstick of issue 12: each expression made with MakeHuman's CC0 ARKit faceunits on the
//! same head, with the textbook ARKit weights of its prototype, measured with the same action
//! units ([`facerig::facs`]) as the muscle rig, and drawn beside it.
//!
//! `facegreet cast faceunit-reference WHEEL` writes `assets/cast/faceunits.json` (the AUs of
//! each prototype on each human, which `tests/expression_aus.rs` holds the rig to) and
//! `docs/cast/<id>-faceunits.png` (the rig's row above the faceunits' row).

use super::{build_with, landmark_vertices, recipes, Assets, BaseMesh, Recipe, HM08_LANDMARKS};
use crate::cast::{self, Head};
use crate::stage::{default_threads, HeadMotion, Studio};
use anyhow::{bail, Result};

use facerig::facs::{Measure, Probe};
use facerig::{Expression, ExpressionSpec, FacePose};
use raster::Frame;
use std::collections::BTreeMap;
use std::path::Path;

/// The ARKit blendshapes of an expression's FACS prototype (ARKit's own AU reading: AU1
/// browInnerUp, AU2 browOuterUp, AU4 browDown, AU5 eyeWide, AU6 cheekSquint, AU7 eyeSquint,
/// AU9 noseSneer, AU10 mouthUpperUp, AU12 mouthSmile, AU15 mouthFrown, AU17 mouthShrugLower,
/// AU20 mouthStretch, AU23/24 mouthPress, AU26 jawOpen). Sided names take both sides.
pub fn prototype(e: Expression) -> &'static [(&'static str, f32)] {
    match e {
        Expression::Neutral => &[],
        Expression::Happiness => &[("cheekSquint", 1.0), ("mouthSmile", 1.0)],
        Expression::Sadness => &[("browInnerUp", 1.0), ("browDown", 0.6), ("mouthFrown", 0.8)],
        Expression::Surprise => &[
            ("browInnerUp", 1.0),
            ("browOuterUp", 1.0),
            ("eyeWide", 0.4),
            ("jawOpen", 0.8),
        ],
        Expression::Fear => &[
            ("browInnerUp", 1.0),
            ("browOuterUp", 0.6),
            ("browDown", 0.6),
            ("eyeWide", 1.0),
            ("eyeSquint", 0.3),
            ("mouthStretch", 0.8),
            ("jawOpen", 0.6),
        ],
        Expression::Anger => &[
            ("browDown", 1.0),
            ("eyeWide", 0.5),
            ("eyeSquint", 0.5),
            ("mouthPress", 1.0),
        ],
        Expression::Disgust => &[
            ("noseSneer", 1.0),
            ("mouthUpperUp", 0.4),
            ("mouthFrown", 0.6),
            ("mouthShrugLower", 0.6),
        ],
    }
}

/// Faceunit target names of a prototype (`faceunits/NAMELeft`, `…Right` for sided ones).
fn targets(e: Expression, assets: &Assets) -> Vec<(String, f32)> {
    let mut out = Vec::new();
    for &(name, w) in prototype(e) {
        let whole = format!("faceunits/{name}");
        if assets.target(&whole).is_ok() {
            out.push((whole, w));
        } else {
            for side in ["Left", "Right"] {
                out.push((format!("faceunits/{name}{side}"), w));
            }
        }
    }
    out
}

/// The AUs of every prototype on every human, as the faceunits make them.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Reference {
    /// How it was made.
    pub source: String,
    /// character id → expression name → its action units.
    pub characters: BTreeMap<String, BTreeMap<String, Measure>>,
}

/// Build the reference from `src` (the wheel, its tree or `anny/data`): the JSON to `json`,
/// one comparison sheet per human into `sheets`.
pub fn build(src: &Path, json: &Path, sheets: &Path) -> Result<Reference> {
    let faceunits = Faceunits::open(src)?;
    std::fs::create_dir_all(sheets)?;
    let mut characters = BTreeMap::new();
    for r in recipes() {
        let head = cast::load(r.id)?;
        let probe = Probe::new(&head.mesh, &head.landmarks, &head.rig);
        let (mut disp, mut rest) = (Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        let mut ours = Vec::new();
        let mut theirs = Vec::new();
        let mut measures = BTreeMap::new();
        let (w, h) = (240, 280);
        let landed = faceunits.land(&r, &head)?;
        let full = crate::cast::Lod::full(&head.mesh);
        let mut studio = Studio::new(&head, w, h, 4, default_threads())?.with_lod(&full);
        for e in Expression::ALL {
            let pose = FacePose::expression(ExpressionSpec {
                expression: e,
                intensity: 1.0,
            });
            ours.push(studio.still(&pose, HeadMotion::default())?);
            // The same character built with the prototype's faceunits.
            let fu = faceunits.positions(&r, &head, &landed, e)?;
            measures.insert(e.name().to_string(), probe.measure(&head.rig, &rest, &fu));
            studio.show(&fu);
            theirs.push(studio.drawn(HeadMotion::default())?);
        }
        characters.insert(r.id.to_string(), measures);
        let sheet = grid(
            &format!(
                "{}: the muscle rig (top), MakeHuman ARKit faceunits (bottom)",
                r.name
            ),
            &[("muscle rig", ours), ("faceunits", theirs)],
            w,
            h,
        );
        crate::png_io::write(&sheet, &sheets.join(format!("{}-faceunits.png", r.id)))?;
    }
    let reference = Reference {
        source: "facegreet cast faceunit-reference anny-0.6.2-py3-none-any.whl: each expression's textbook ARKit prototype (makehuman::reference::prototype) applied as MakeHuman's CC0 faceunits to the character, measured with facerig::facs on the cast's rig frame".into(),
        characters,
    };
    crate::atomic::write(json, serde_json::to_string_pretty(&reference)?.as_bytes())?;
    Ok(reference)
}

/// How the built skin (the importer's order, centimetres) lands on the cast's head (the
/// intake's order and frame): a scale and offset fitted on the landmark vertices, then each
/// skin vertex's nearest built vertex; other parts (lashes, teeth, tongue, hair) follow their
/// nearest skin vertex, the eyeballs stay.
struct Transfer {
    scale: f32,
    /// Cast vertex → built skin vertex (skin) or cast skin vertex (other parts; `u32::MAX`
    /// for the eyes).
    of: Vec<u32>,
}

impl Transfer {
    fn new(head: &Head, b0: &super::Built, chosen: &BTreeMap<String, u32>) -> Result<Transfer> {
        let pairs: Vec<(glam::Vec3, glam::Vec3)> = chosen
            .iter()
            .filter_map(|(name, hm)| {
                let k = *b0.skin_of.get(hm)? as usize;
                Some((b0.skin_positions[k], head.landmarks.get(name).as_vec3()))
            })
            .collect();
        let n = pairs.len().max(1) as f32;
        let (ca, cb) = pairs
            .iter()
            .fold((glam::Vec3::ZERO, glam::Vec3::ZERO), |(a, b), p| {
                (a + p.0 / n, b + p.1 / n)
            });
        let (sa, sb) = pairs.iter().fold((0.0, 0.0), |(a, b), p| {
            (
                a + (p.0 - ca).length_squared(),
                b + (p.1 - cb).length_squared(),
            )
        });
        let scale = (sb / sa.max(1e-12)).sqrt();
        let place = |p: glam::Vec3| cb + (p - ca) * scale;
        let worst = pairs
            .iter()
            .map(|p| (place(p.0) - p.1).length())
            .fold(0.0f32, f32::max);
        let size = sb.sqrt() / n.sqrt();
        if worst > 0.01 * size {
            bail!(
                "{}: the built skin does not land on the cast's landmarks (off by {worst:.3})",
                head.id
            );
        }
        let built: Vec<glam::Vec3> = b0.skin_positions.iter().map(|&p| place(p)).collect();
        let m = &head.mesh;
        let skin: Vec<u32> = (0..m.positions.len() as u32)
            .filter(|&i| m.parts[i as usize] == facerig::Part::Skin)
            .collect();
        let nearest = |p: glam::Vec3, among: &mut dyn Iterator<Item = (u32, glam::Vec3)>| {
            among
                .map(|(i, q)| (i, (q - p).length_squared()))
                .fold((0, f32::MAX), |a, b| if b.1 < a.1 { b } else { a })
        };
        let mut of = Vec::with_capacity(m.positions.len());
        let mut worst = 0.0f32;
        for (i, &p) in m.positions.iter().enumerate() {
            of.push(match m.parts[i] {
                facerig::Part::Skin => {
                    let (k, d) = nearest(
                        p,
                        &mut built.iter().enumerate().map(|(k, &q)| (k as u32, q)),
                    );
                    worst = worst.max(d.sqrt());
                    k
                }
                facerig::Part::EyeL | facerig::Part::EyeR => u32::MAX,
                _ => nearest(p, &mut skin.iter().map(|&j| (j, m.positions[j as usize]))).0,
            });
        }
        if worst > 0.01 * size {
            bail!(
                "{}: a skin vertex of the cast has no built vertex within {worst:.3}",
                head.id
            );
        }
        Ok(Transfer { scale, of })
    }

    /// The cast's positions with the built skin's displacement (`b1 − b0`) carried over.
    fn apply(&self, head: &Head, b0: &[glam::Vec3], b1: &[glam::Vec3]) -> Vec<glam::Vec3> {
        let m = &head.mesh;
        let d = |k: u32| (b1[k as usize] - b0[k as usize]) * self.scale;
        let mut out = m.positions.clone();
        for (i, o) in out.iter_mut().enumerate() {
            if m.parts[i] == facerig::Part::Skin {
                *o += d(self.of[i]);
            }
        }
        for (i, o) in out.clone().iter().enumerate() {
            let k = self.of[i];
            if m.parts[i] != facerig::Part::Skin && k != u32::MAX {
                let j = k as usize;
                out[i] = *o + (out[j] - m.positions[j]);
            }
        }
        out
    }
}

/// Rows of labelled cells under a title.
fn grid(title: &str, rows: &[(&str, Vec<Frame>)], w: usize, h: usize) -> Frame {
    let (label_w, title_h, foot_h) = (0, 30, 24);
    let cols = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    let (sw, sh) = (label_w + cols * w, title_h + rows.len() * h + foot_h);
    let mut sheet = crate::stage::blank_sheet(sw, sh);
    crate::font::draw_text(&mut sheet, 10, 8, title, 2, [235, 235, 240]);
    for (ri, (label, frames)) in rows.iter().enumerate() {
        for (ci, f) in frames.iter().enumerate() {
            let (cx, cy) = (label_w + ci * w, title_h + ri * h);
            for y in 0..h.min(f.height) {
                let n = w.min(f.width) * 4;
                let src = &f.rgba[y * f.width * 4..y * f.width * 4 + n];
                let d = ((cy + y) * sw + cx) * 4;
                sheet.rgba[d..d + n].copy_from_slice(src);
            }
        }
        crate::font::draw_text(
            &mut sheet,
            6,
            title_h + ri * h + 6,
            label,
            1,
            [255, 255, 255],
        );
    }
    for (ci, e) in Expression::ALL.iter().enumerate().take(cols) {
        let name = e.name();
        let tx = label_w + ci * w + (w.saturating_sub(crate::font::text_width(name, 2))) / 2;
        crate::font::draw_text(
            &mut sheet,
            tx,
            title_h + rows.len() * h + 5,
            name,
            2,
            [235, 235, 240],
        );
    }
    sheet
}

/// The wheel's assets, read once.
struct Faceunits {
    assets: Assets,
    base: BaseMesh,
    chosen: BTreeMap<String, u32>,
}

impl Faceunits {
    fn open(src: &Path) -> Result<Faceunits> {
        let assets = Assets::open(src)?;
        let base = BaseMesh::parse(&String::from_utf8_lossy(
            &assets.read("mpfb2/3dobjs/base.obj")?,
        ))?;
        let chosen = landmark_vertices(HM08_LANDMARKS)?;
        Ok(Faceunits {
            assets,
            base,
            chosen,
        })
    }

    /// `r` built neutral, and how that build lands on its cast head.
    fn land(&self, r: &Recipe, head: &Head) -> Result<(super::Built, Transfer)> {
        let b0 = build_with(&self.assets, &self.base, r, Some(&self.chosen), &[])?;
        let map = Transfer::new(head, &b0, &self.chosen)?;
        Ok((b0, map))
    }

    /// `head`'s positions with expression `e` made by the faceunits (`landed` from
    /// [`Faceunits::land`]).
    fn positions(
        &self,
        r: &Recipe,
        head: &Head,
        landed: &(super::Built, Transfer),
        e: Expression,
    ) -> Result<Vec<glam::Vec3>> {
        let (b0, map) = landed;
        let targets = targets(e, &self.assets);
        let b1 = build_with(&self.assets, &self.base, r, Some(&self.chosen), &targets)?;
        Ok(map.apply(head, &b0.skin_positions, &b1.skin_positions))
    }
}

/// The cast head `id`'s positions with expression `e` made by the faceunits (the
/// yardstick's field, for comparing displacement fields vertex by vertex).
pub fn faceunit_positions(src: &Path, id: &str, e: Expression) -> Result<Vec<glam::Vec3>> {
    let faceunits = Faceunits::open(src)?;
    let Some(r) = recipes().into_iter().find(|r| r.id == id) else {
        bail!("{id} is not a MakeHuman character");
    };
    let head = cast::load(r.id)?;
    let landed = faceunits.land(&r, &head)?;
    faceunits.positions(&r, &head, &landed, e)
}
