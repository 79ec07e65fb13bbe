//! The human cast from MakeHuman's CC0 assets (issue 12): `facegreet cast import-makehuman
//! WHEEL_OR_DIR` builds each [`Recipe`] from the hm08 base mesh and its targets into a GLB of
//! named parts (skin, eyes, teeth, tongue, lashes, hair) plus its landmarks, which then go
//! through the same intake an uploaded character takes. Not needed at run time: the results
//! are committed under `assets/cast/`.
//!
//! Files: `assets` (reading the wheel), `subdiv` (Catmull–Clark), `glb` (writing), `parts`
//! (eyes, hair, brows: our own).

pub mod assets;
pub mod glb;
mod parts;
pub mod reference;
pub mod subdiv;

use anyhow::{bail, Context, Result};
pub use assets::{Assets, BaseMesh, Target};
use glam::Vec3;
use std::collections::BTreeMap;

/// Hair, as modelled here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hair {
    /// None: the scalp shows.
    Bald,
    /// A horseshoe of short hair round the sides and back.
    Receding,
    /// Close-cropped.
    Cropped,
    /// Short with some volume on top.
    Short,
    /// Thick and round (an afro or curls).
    Curly,
    /// Short hair drawn back into a bun.
    Bun,
}

/// One character of the cast.
#[derive(Debug, Clone)]
pub struct Recipe {
    /// Stable id.
    pub id: &'static str,
    /// Display name.
    pub name: &'static str,
    /// African, Asian and Caucasian shares (MakeHuman's ethnic mix; they sum to 1).
    pub mix: [f32; 3],
    /// 0 female … 1 male.
    pub male: f32,
    /// Age in years (1–90).
    pub age: f32,
    /// Face targets `(path under mpfb2/targets without the extension, weight)`.
    pub face: &'static [(&'static str, f32)],
    /// Skin, sRGB.
    pub skin: [f32; 3],
    /// Lips, sRGB.
    pub lips: [f32; 3],
    /// Hair, sRGB.
    pub hair_colour: [f32; 3],
    /// Brows, sRGB.
    pub brows: [f32; 3],
    /// Iris, sRGB.
    pub iris: [f32; 3],
    /// Shirt, sRGB.
    pub cloth: [f32; 3],
    /// Hair style.
    pub hair: Hair,
}

/// The cast: six people of different ages, sexes and ethnicities.
pub fn recipes() -> Vec<Recipe> {
    vec![
        Recipe {
            id: "amara",
            name: "Amara",
            mix: [0.9, 0.0, 0.1],
            male: 0.0,
            age: 27.0,
            face: &[
                ("nose/nose-flaring-incr", 0.4),
                ("mouth/mouth-lowerlip-volume-incr", 0.3),
                ("mouth/mouth-upperlip-volume-incr", 0.3),
                ("chin/chin-width-decr", 0.2),
            ],
            skin: [0.45, 0.29, 0.20],
            lips: [0.42, 0.22, 0.20],
            hair_colour: [0.11, 0.08, 0.06],
            brows: [0.05, 0.04, 0.03],
            iris: [0.25, 0.14, 0.07],
            cloth: [0.95, 0.62, 0.10],
            hair: Hair::Curly,
        },
        Recipe {
            id: "kenji",
            name: "Kenji",
            mix: [0.0, 0.95, 0.05],
            male: 1.0,
            age: 36.0,
            face: &[
                ("nose/nose-point-width-decr", 0.3),
                ("chin/chin-prominent-incr", 0.3),
                ("mouth/mouth-scale-horiz-incr", 0.2),
            ],
            skin: [0.82, 0.64, 0.50],
            lips: [0.74, 0.48, 0.44],
            hair_colour: [0.10, 0.09, 0.08],
            brows: [0.06, 0.05, 0.045],
            iris: [0.18, 0.11, 0.06],
            cloth: [0.16, 0.32, 0.55],
            hair: Hair::Short,
        },
        Recipe {
            id: "rosa",
            name: "Rosa",
            mix: [0.05, 0.05, 0.9],
            male: 0.0,
            age: 64.0,
            face: &[
                ("nose/nose-hump-incr", 0.3),
                ("mouth/mouth-upperlip-volume-decr", 0.3),
                ("cheek/l-cheek-bones-incr", 0.3),
                ("cheek/r-cheek-bones-incr", 0.3),
            ],
            skin: [0.85, 0.68, 0.58],
            lips: [0.78, 0.45, 0.46],
            hair_colour: [0.88, 0.87, 0.85],
            brows: [0.55, 0.52, 0.50],
            iris: [0.30, 0.45, 0.60],
            cloth: [0.55, 0.20, 0.40],
            hair: Hair::Bun,
        },
        Recipe {
            id: "kwame",
            name: "Kwame",
            mix: [1.0, 0.0, 0.0],
            male: 1.0,
            age: 48.0,
            face: &[
                ("nose/nose-scale-horiz-incr", 0.3),
                ("chin/chin-width-incr", 0.3),
                ("eyebrows/eyebrows-trans-down", 0.3),
            ],
            skin: [0.32, 0.20, 0.14],
            lips: [0.30, 0.17, 0.15],
            hair_colour: [0.09, 0.07, 0.06],
            brows: [0.04, 0.035, 0.03],
            iris: [0.16, 0.09, 0.05],
            cloth: [0.20, 0.50, 0.30],
            hair: Hair::Cropped,
        },
        Recipe {
            id: "lin",
            name: "Lin",
            mix: [0.0, 1.0, 0.0],
            male: 0.0,
            age: 9.0,
            face: &[
                ("eyes/l-eye-scale-incr", 0.3),
                ("eyes/r-eye-scale-incr", 0.3),
            ],
            skin: [0.86, 0.69, 0.56],
            lips: [0.85, 0.50, 0.50],
            hair_colour: [0.10, 0.085, 0.075],
            brows: [0.06, 0.05, 0.04],
            iris: [0.15, 0.09, 0.05],
            cloth: [0.90, 0.35, 0.45],
            hair: Hair::Short,
        },
        Recipe {
            id: "walter",
            name: "Walter",
            mix: [0.0, 0.0, 1.0],
            male: 1.0,
            age: 74.0,
            face: &[
                ("nose/nose-scale-vert-incr", 0.4),
                ("nose/nose-point-down", 0.3),
                ("chin/chin-prominent-incr", 0.2),
            ],
            skin: [0.84, 0.64, 0.55],
            lips: [0.72, 0.44, 0.42],
            hair_colour: [0.80, 0.79, 0.77],
            brows: [0.62, 0.60, 0.58],
            iris: [0.35, 0.50, 0.55],
            cloth: [0.35, 0.30, 0.25],
            hair: Hair::Receding,
        },
    ]
}

/// sRGB 0..1 to linear light.
pub fn linear(c: [f32; 3]) -> Vec3 {
    let f = |x: f32| {
        if x <= 0.04045 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        }
    };
    Vec3::new(f(c[0]), f(c[1]), f(c[2]))
}

/// MakeHuman's macro targets for a mix, sex and age, with their weights: each
/// `{race}-{sex}-{age}` target weighted race × sex × age, the age between its two nearest
/// anchors (1, 11, 25, 90 years).
pub fn macro_weights(mix: [f32; 3], male: f32, age: f32) -> Vec<(String, f32)> {
    let anchors = [
        (1.0, "baby"),
        (11.0, "child"),
        (25.0, "young"),
        (90.0, "old"),
    ];
    let a = age.clamp(1.0, 90.0);
    let mut ages = Vec::new();
    for w in anchors.windows(2) {
        let ((a0, n0), (a1, n1)) = (w[0], w[1]);
        if a >= a0 && a <= a1 {
            let t = (a - a0) / (a1 - a0);
            ages = vec![(n0, 1.0 - t), (n1, t)];
            break;
        }
    }
    let sexes = [("female", 1.0 - male), ("male", male)];
    let races = ["african", "asian", "caucasian"];
    let mut out = Vec::new();
    for (r, &rw) in races.iter().zip(&mix) {
        for &(s, sw) in &sexes {
            for &(g, gw) in &ages {
                let w = rw * sw * gw;
                if w > 1e-4 {
                    out.push((format!("macrodetails/{r}-{s}-{g}"), w));
                }
            }
        }
    }
    // The universal shape for average muscle and weight (some of these are empty).
    for &(s, sw) in &sexes {
        for &(g, gw) in &ages {
            let w = sw * gw;
            if w > 1e-4 {
                out.push((
                    format!("macrodetails/universal-{s}-{g}-averagemuscle-averageweight"),
                    w,
                ));
            }
        }
    }
    out
}

/// The landmark vertices on the hm08 topology: name → base.obj vertex index (defined once,
/// every variant gets its rig from the same vertices).
pub const HM08_LANDMARKS: &str = include_str!("hm08-landmarks.json");

/// Parse [`HM08_LANDMARKS`] (or another such file).
pub fn landmark_vertices(json: &str) -> Result<BTreeMap<String, u32>> {
    let v: serde_json::Value = serde_json::from_str(json)?;
    let pts = v
        .get("vertices")
        .and_then(|p| p.as_object())
        .context("no `vertices`")?;
    let mut out = BTreeMap::new();
    for (k, i) in pts {
        out.insert(k.clone(), i.as_u64().context("a vertex index")? as u32);
    }
    for r in facerig::landmarks::REQUIRED {
        if !out.contains_key(r) {
            bail!("the hm08 landmark file lacks `{r}`");
        }
    }
    Ok(out)
}

/// A built character: the GLB's bytes and, by base vertex, where each hm08 vertex went in the
/// GLB's skin primitive (the skin primitive comes first, so its vertex `i` is the file's
/// vertex `i`).
pub struct Built {
    /// The GLB.
    pub glb: Vec<u8>,
    /// hm08 vertex → skin vertex.
    pub skin_of: BTreeMap<u32, u32>,
    /// The skin's positions as written (centimetres).
    pub skin_positions: Vec<Vec3>,
    /// Triangles in the file.
    pub triangles: usize,
}

/// Build one character. `landmarks` (hm08 vertex per name) places the painted brows; without
/// it (the first run, when the landmark vertices are being chosen) the brows are left out.
pub fn build(
    assets: &Assets,
    base: &BaseMesh,
    r: &Recipe,
    landmarks: Option<&BTreeMap<String, u32>>,
) -> Result<Built> {
    build_with(assets, base, r, landmarks, &[])
}

/// [`build`] with more targets on top (faceunits, for the reference of [`reference`]).
pub fn build_with(
    assets: &Assets,
    base: &BaseMesh,
    r: &Recipe,
    landmarks: Option<&BTreeMap<String, u32>>,
    extra: &[(String, f32)],
) -> Result<Built> {
    let mut pos = base.positions.clone();
    for (name, w) in macro_weights(r.mix, r.male, r.age) {
        match assets.target(&name) {
            Ok(t) => t.apply(&mut pos, w),
            // An empty or absent universal target changes nothing; a race one must be there.
            Err(_) if name.contains("universal") => {}
            Err(e) => return Err(e),
        }
    }
    for &(name, w) in r.face {
        assets.target(name)?.apply(&mut pos, w);
    }
    for (name, w) in extra {
        assets.target(name)?.apply(&mut pos, *w);
    }
    // Decimetres to centimetres.
    for p in &mut pos {
        *p *= 10.0;
    }
    parts::assemble(assets, base, &pos, r, landmarks)
}

/// One character written by [`import`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct Written {
    /// Id.
    pub id: String,
    /// The GLB's path.
    pub glb: std::path::PathBuf,
    /// Its size in bytes.
    pub bytes: usize,
    /// Triangles in the file.
    pub triangles: usize,
}

/// Build every recipe from `src` (the wheel, its tree or `anny/data`) into `out`:
/// `<id>.glb`, `<id>.landmarks.json` (in the intake's frame, from the hm08 landmark
/// vertices), `NOTICE.md`. With `pick` the landmark vertices are chosen first: the intake's
/// guesses on the first character snapped to the nearest hm08 vertex, written to `pick`.
pub fn import(
    src: &std::path::Path,
    out: &std::path::Path,
    pick: Option<&std::path::Path>,
) -> Result<Vec<Written>> {
    let assets = Assets::open(src)?;
    let base = BaseMesh::parse(&String::from_utf8_lossy(
        &assets.read("mpfb2/3dobjs/base.obj")?,
    ))?;
    std::fs::create_dir_all(out)?;
    let recipes = recipes();
    let chosen = match pick {
        Some(path) => {
            let b = build(&assets, &base, &recipes[0], None)?;
            let i = take_in(&b.glb, out, recipes[0].id)?;
            let back: BTreeMap<u32, u32> = b.skin_of.iter().map(|(&h, &s)| (s, h)).collect();
            // hm08's mirror table: `index mirror side`.
            let mirror: BTreeMap<u32, u32> =
                String::from_utf8_lossy(&assets.read("mpfb2/mesh_metadata/hm08.mirror")?)
                    .lines()
                    .filter_map(|l| {
                        let mut w = l.split_whitespace();
                        Some((w.next()?.parse().ok()?, w.next()?.parse().ok()?))
                    })
                    .collect();
            let mut vertices = serde_json::Map::new();
            for g in &i.report.guesses {
                let p = glam::DVec3::from(g.point).as_vec3();
                let (h, _) = back
                    .iter()
                    .map(|(&s, &h)| (h, i.mesh.positions[s as usize].distance_squared(p)))
                    .fold((0, f32::MAX), |a, b| if b.1 < a.1 { b } else { a });
                vertices.insert(g.name.clone(), h.into());
            }
            // The right side is the left's mirror image, so the rig is symmetric on a
            // symmetric face.
            let lefts: Vec<(String, u32)> = vertices
                .iter()
                .filter(|(k, _)| k.ends_with("_l"))
                .filter_map(|(k, v)| Some((k.clone(), v.as_u64()? as u32)))
                .collect();
            for (k, v) in lefts {
                if let Some(&m) = mirror.get(&v) {
                    vertices.insert(format!("{}_r", &k[..k.len() - 2]), m.into());
                }
            }
            let json = serde_json::json!({
                "source": format!("the intake's guesses on `{}` snapped to the nearest hm08 base vertex (facegreet cast import-makehuman --pick-landmarks), then checked by eye", recipes[0].id),
                "vertices": vertices,
            });
            std::fs::write(path, serde_json::to_string_pretty(&json)?)?;
            landmark_vertices(&json.to_string())?
        }
        None => landmark_vertices(HM08_LANDMARKS)?,
    };
    let mut written = Vec::new();
    for r in &recipes {
        let b = build(&assets, &base, r, Some(&chosen))?;
        let i = take_in(&b.glb, out, r.id)?;
        let n = b.skin_positions.len();
        if i.mesh.positions.len() < n {
            bail!(
                "the intake kept {} vertices of {}'s {n} skin vertices",
                i.mesh.positions.len(),
                r.id
            );
        }
        let points: BTreeMap<String, [f64; 3]> = chosen
            .iter()
            .map(|(name, &h)| {
                let s = b.skin_of[&h] as usize;
                (name.clone(), i.mesh.positions[s].as_dvec3().to_array())
            })
            .collect();
        let lm = facerig::Landmarks::new(
            format!(
                "hm08 landmark vertices of MakeHuman's base mesh, on {} as the intake frames it",
                r.name
            ),
            points,
        )?;
        let glb_path = out.join(format!("{}.glb", r.id));
        crate::atomic::write(&glb_path, &b.glb)?;
        crate::atomic::write(
            &out.join(format!("{}.landmarks.json", r.id)),
            lm.to_json().as_bytes(),
        )?;
        written.push(Written {
            id: r.id.into(),
            glb: glb_path,
            bytes: b.glb.len(),
            triangles: b.triangles,
        });
    }
    let licence = assets
        .read("mpfb2/LICENSE.md")
        .map(|b| {
            String::from_utf8_lossy(&b)
                .lines()
                .next()
                .unwrap_or("")
                .trim_start_matches('#')
                .trim()
                .to_string()
        })
        .unwrap_or_default();
    let notice = format!(
        "# The human cast\n\nBuilt by `facegreet cast import-makehuman anny-0.6.2-py3-none-any.whl` from MakeHuman's\n\
         hm08 base mesh, its macro and face targets and its greyscale masks, as the PyPI wheel\n\
         `anny` 0.6.2 ships them under `anny/data/mpfb2` ({licence}; copyright waived by Data\n\
         Collection AB, Joel Palmius and Jonas Hauquier, see `mpfb2/LICENSE.md` in the wheel).\n\
         The eyeballs, hair, brows, colours and the cut are facegreet's own. Characters:\n\n{}\n",
        recipes.iter().map(|r| format!("- `{}`: {}, {:.0} years, mix (African, Asian, Caucasian) {:?}, {}", r.id, r.name, r.age, r.mix, if r.male > 0.5 { "male" } else { "female" })).collect::<Vec<_>>().join("\n")
    );
    std::fs::write(out.join("NOTICE.md"), notice)?;
    Ok(written)
}

/// The intake's view of a built GLB; a refused one is kept as `<id>.refused.glb` to look at.
fn take_in(glb: &[u8], out: &std::path::Path, id: &str) -> Result<crate::intake::Intake> {
    crate::intake::inspect(glb, &crate::intake::Limits::default(), &Default::default()).map_err(
        |e| {
            let kept = out.join(format!("{id}.refused.glb"));
            let _ = std::fs::write(&kept, glb);
            anyhow::anyhow!("the intake refused {id} (kept as {}): {e}", kept.display())
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn macro_weights_blend_the_two_nearest_ages_and_sum_to_one() {
        let w = macro_weights([0.5, 0.0, 0.5], 1.0, 57.5);
        let races: f32 = w
            .iter()
            .filter(|(n, _)| !n.contains("universal"))
            .map(|(_, x)| x)
            .sum();
        assert!((races - 1.0).abs() < 1e-5, "{w:?}");
        let young: f32 = w
            .iter()
            .filter(|(n, _)| n.ends_with("-male-young"))
            .map(|(_, x)| x)
            .sum();
        assert!((young - 0.5).abs() < 1e-5, "{w:?}");
        assert!(
            w.iter()
                .all(|(n, _)| !n.contains("female") && !n.contains("/asian")),
            "{w:?}"
        );
    }

    #[test]
    fn srgb_to_linear_matches_the_standard() {
        let l = linear([0.5, 0.0, 1.0]);
        assert!((l.x - 0.21404).abs() < 1e-4);
        assert_eq!(l.y, 0.0);
        assert!((l.z - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_landmark_file_names_every_required_point() {
        let v = landmark_vertices(HM08_LANDMARKS).unwrap();
        assert!(
            v.values().all(|&i| i < 13380),
            "landmarks are on the body, not helpers"
        );
    }
}
