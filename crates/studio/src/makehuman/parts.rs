//! From the morphed hm08 vertices to the parts of a character: the head, neck and shoulders
//! cut from the body and subdivided, coloured from our own palette with the wheel's greyscale
//! masks (lips, inside of the mouth, ears); our own eyeballs in place of the 72-vertex helper
//! spheres; the helper teeth, tongue and upper lashes; a hair cap grown from the scalp; brows
//! painted along the brow landmarks.

use super::assets::{Assets, BaseMesh};
use super::glb::{self, Prim};
use super::subdiv::{catmull_clark, Poly};
use super::{linear, Built, Hair, Recipe};
use anyhow::{Context, Result};
use glam::Vec3;
use std::collections::{BTreeMap, HashMap};

mod hair;

/// Where the ears' mask sits among a skin vertex's attributes (colour, 0, ear, lid, jaw).
const EAR: usize = 4;
use hair::{hair_cap, hair_mask, HAIR_PAINT};

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A small deterministic hash noise in 0..1 (hair and iris texture).
fn noise(p: Vec3, scale: f32) -> f32 {
    let q = (p * scale).floor();
    let h = (q.x as i32).wrapping_mul(73_856_093)
        ^ (q.y as i32).wrapping_mul(19_349_663)
        ^ (q.z as i32).wrapping_mul(83_492_791);
    ((h as u32).wrapping_mul(2_654_435_761) >> 8) as f32 / (1u32 << 24) as f32
}

/// Smooth value noise in 0..1 (trilinear between lattice hashes): hair volume without facets.
fn smooth_noise(p: Vec3, scale: f32) -> f32 {
    let q = p * scale;
    let (b, f) = (q.floor(), q - q.floor());
    let f = f * f * (Vec3::splat(3.0) - 2.0 * f);
    let at = |dx: f32, dy: f32, dz: f32| noise((b + Vec3::new(dx, dy, dz)) / scale, scale);
    let x00 = at(0., 0., 0.) + (at(1., 0., 0.) - at(0., 0., 0.)) * f.x;
    let x10 = at(0., 1., 0.) + (at(1., 1., 0.) - at(0., 1., 0.)) * f.x;
    let x01 = at(0., 0., 1.) + (at(1., 0., 1.) - at(0., 0., 1.)) * f.x;
    let x11 = at(0., 1., 1.) + (at(1., 1., 1.) - at(0., 1., 1.)) * f.x;
    let y0 = x00 + (x10 - x00) * f.y;
    let y1 = x01 + (x11 - x01) * f.y;
    y0 + (y1 - y0) * f.z
}

struct Box3 {
    lo: Vec3,
    hi: Vec3,
}

impl Box3 {
    fn of(pos: &[Vec3], idx: &[u32]) -> Box3 {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &i in idx {
            lo = lo.min(pos[i as usize]);
            hi = hi.max(pos[i as usize]);
        }
        Box3 { lo, hi }
    }
    fn centre(&self) -> Vec3 {
        (self.lo + self.hi) * 0.5
    }
}

/// A helper group (or a cut of the body) as a polygon mesh of its own, with the base vertex
/// each of its vertices came from.
fn sub_poly(
    base: &BaseMesh,
    pos: &[Vec3],
    keep: impl Fn(&[u32]) -> bool,
    group: u16,
) -> (Poly, Vec<u32>) {
    let mut map: HashMap<u32, u32> = HashMap::new();
    let mut orig = Vec::new();
    let mut faces = Vec::new();
    for f in base.faces.iter().filter(|f| f.group == group && keep(&f.v)) {
        let face =
            f.v.iter()
                .map(|&v| {
                    *map.entry(v).or_insert_with(|| {
                        orig.push(v);
                        (orig.len() - 1) as u32
                    })
                })
                .collect();
        faces.push(face);
    }
    let positions = orig.iter().map(|&v| pos[v as usize]).collect();
    (
        Poly {
            positions,
            attrs: vec![0.0; orig.len()],
            k: 1,
            faces,
        },
        orig,
    )
}

/// The head's frame, in centimetres.
struct Frame {
    eye_l: (Vec3, f32),
    eye_r: (Vec3, f32),
    eye_y: f32,
    top_y: f32,
    neck_y: f32,
    zc: f32,
}

pub(super) fn assemble(
    assets: &Assets,
    base: &BaseMesh,
    pos: &[Vec3],
    r: &Recipe,
    landmarks: Option<&BTreeMap<String, u32>>,
) -> Result<Built> {
    let group = |n: &str| {
        base.group(n)
            .with_context(|| format!("base.obj has no group {n}"))
    };
    let centre = |n: &str| Box3::of(pos, &base.group_vertices(n)).centre();
    let eye = |n: &str| {
        let b = Box3::of(pos, &base.group_vertices(n));
        let e = (b.hi - b.lo) * 0.5;
        (b.centre(), (e.x + e.y + e.z) / 3.0)
    };
    let body = group("body")?;
    let body_v = base.group_vertices("body");
    let neck = centre("joint-neck");
    let shoulder = centre("joint-l-shoulder");
    let top_y = body_v
        .iter()
        .map(|&i| pos[i as usize].y)
        .fold(f32::MIN, f32::max);
    let (eye_l, eye_r) = (eye("helper-l-eye"), eye("helper-r-eye"));
    let eye_y = (eye_l.0.y + eye_r.0.y) / 2.0;
    let head: Vec<f32> = body_v
        .iter()
        .map(|&i| pos[i as usize])
        .filter(|p| p.y > eye_y && p.x.abs() < 2.0)
        .map(|p| p.z)
        .collect();
    let zc = (head.iter().fold(f32::MAX, |a, &b| a.min(b))
        + head.iter().fold(f32::MIN, |a, &b| a.max(b)))
        / 2.0;
    let fr = Frame {
        eye_l,
        eye_r,
        eye_y,
        top_y,
        neck_y: neck.y,
        zc,
    };
    let head_h = top_y - neck.y;
    let y_cut = neck.y - 0.36 * head_h;
    let x_cut = 0.85 * shoulder.x;

    // The skin: head, neck and shoulders.
    let (mut skin, orig) = sub_poly(
        base,
        pos,
        |v| {
            v.iter()
                .all(|&i| pos[i as usize].y > y_cut && pos[i as usize].x.abs() < x_cut)
        },
        body,
    );
    let uvs = base.vertex_uvs();
    let lips = assets.mask("lips")?;
    let mouth_in = assets.mask("inside-mouth")?;
    let ears = assets.mask("ears")?;
    let c_skin = linear(r.skin);
    let c_lips = linear(r.lips);
    // The colours of the inside, the teeth, tongue and eyes are what these heads showed while
    // the intake multiplied every vertex colour by its part's default (fixed in session 31):
    // the mouth's shading by depth was tuned on them.
    let c_mouth = linear([0.31, 0.07, 0.05]);
    // The lids: how far each vertex moves in MakeHuman's CC0 eyeBlink faceunits (upper lid
    // down, lower lid up), as weights for the rig's lid rotation (1 at each margin).
    let lid_of = lid_weights(assets, base)?;
    // The jaw: how far MakeHuman's jawOpen faceunit moves each vertex, saturating at 70 % of
    // the chin's travel (the lower lip and chin turn whole; the upper lip's inside stays).
    let jaw_of = jaw_weights(assets, base)?;
    skin.k = 7;
    skin.attrs.clear();
    for &v in &orig {
        let uv = uvs[v as usize];
        let mut c = c_skin.lerp(c_lips, lips.at(uv).powf(0.8));
        c = c.lerp(c_mouth, mouth_in.at(uv));
        let ear = ears.at(uv);
        skin.attrs.extend_from_slice(&[
            c.x,
            c.y,
            c.z,
            0.0,
            ear,
            lid_of[v as usize],
            jaw_of[v as usize],
        ]);
    }
    let skin = catmull_clark(&skin);
    let skin_tris = skin.triangles();
    let mut skin_n = Vec::new();
    facerig::mesh::compute_normals(&skin.positions, &skin_tris, &mut skin_n);

    // Colours: hair on the scalp, brows, the shirt.
    let c_hair = linear(r.hair_colour);
    let c_brow = linear(r.brows);
    let c_cloth = linear(r.cloth);
    let ipd = (fr.eye_l.0 - fr.eye_r.0).length();
    let brows: Vec<[Vec3; 3]> = match landmarks {
        Some(lm) => ["l", "r"]
            .iter()
            .map(|s| {
                let at = |n: &str| -> Vec3 {
                    let i = lm[&format!("brow_{n}_{s}")];
                    orig.iter()
                        .position(|&o| o == i)
                        .map(|k| skin.positions[k])
                        .unwrap_or(pos[i as usize])
                };
                [at("inner"), at("mid"), at("outer")]
            })
            .collect(),
        None => vec![],
    };
    // The inside of the mouth: skin behind the mouth corners' depth, between the lips'
    // outer edges, is the cavity (the wheel's inside-mouth mask misses part of it, which
    // then showed skin-coloured through an open mouth).
    let cavity = landmarks.map(|lm| {
        let at = |n: &str| pos[lm[n] as usize];
        let (cl, cr) = (at("mouth_corner_l"), at("mouth_corner_r"));
        (
            0.5 * (cl.x - cr.x).abs(),
            at("lower_lip_bottom").y - 0.6,
            at("upper_lip_top").y + 0.6,
            cl.z.min(cr.z),
        )
    });
    let mut colors = Vec::with_capacity(skin.positions.len());
    let mut hair_m = Vec::with_capacity(skin.positions.len());
    let mut skin_lid = Vec::with_capacity(skin.positions.len());
    let mut skin_jaw = Vec::with_capacity(skin.positions.len());
    for (i, p) in skin.positions.iter().enumerate() {
        let a = &skin.attrs[i * 7..i * 7 + 7];
        skin_lid.push(a[5]);
        skin_jaw.push(a[6]);
        let mut c = Vec3::new(a[0], a[1], a[2]);
        // The hair mask from the subdivided position itself, so the hairline is a smooth curve
        // (interpolated from the base mesh's coarse quads it zigzags); the ears' mask is the
        // wheel's, carried through the subdivision.
        let m = hair_mask(&fr, r.hair, *p, a[EAR]);
        hair_m.push(m);
        c = c.lerp(c_hair * 0.8, smoothstep(HAIR_PAINT.0, HAIR_PAINT.1, m));
        if let Some((half_w, y0, y1, z_corner)) = cavity {
            let inside = (1.0 - smoothstep(0.9 * half_w, 1.1 * half_w, p.x.abs()))
                * smoothstep(y0 - 0.3, y0 + 0.3, p.y)
                * (1.0 - smoothstep(y1 - 0.3, y1 + 0.3, p.y))
                * smoothstep(0.1, 0.7, z_corner - p.z);
            c = c.lerp(c_mouth, inside);
        }
        for b in &brows {
            let (d, s) = polyline_distance(*p, b);
            let w = ipd / 6.2 * (0.55 - 0.30 * s);
            let hairy = (0.85 + 0.3 * noise(*p, 9.0)).min(1.0);
            let k = (1.0 - smoothstep(0.55 * w, w, d)) * hairy;
            c = c.lerp(c_brow, 0.92 * k);
        }
        // A round neckline, lower in front, rising over the shoulders.
        let collar = fr.neck_y - 0.15 * head_h
            + 0.28 * p.x.abs()
            + 0.05 * head_h * smoothstep(fr.zc + 2.0, fr.zc - 2.0, p.z);
        let shirt = 1.0 - smoothstep(collar - 0.6, collar + 0.6, p.y);
        c = c.lerp(c_cloth, shirt);
        colors.push(c);
    }
    let skin_of: BTreeMap<u32, u32> = orig
        .iter()
        .enumerate()
        .map(|(k, &o)| (o, k as u32))
        .collect();
    let mut prims = vec![Prim {
        name: "skin".into(),
        positions: skin.positions.clone(),
        colors,
        indices: skin_tris.clone(),
        lid: Some(skin_lid),
        jaw: Some(skin_jaw),
    }];

    // Hair: the scalp's quads under the mask, lifted along the normal.
    if let Some(h) = hair_cap(&skin, &skin_n, &hair_m, r, &fr, c_hair) {
        prims.push(h);
    }
    // Eyes.
    let iris = linear(r.iris);
    prims.push(eyeball("eye_l", fr.eye_l, iris));
    prims.push(eyeball("eye_r", fr.eye_r, iris));
    // Teeth, tongue, upper lashes from the helpers.
    for (g, name, colour, steps) in [
        (
            "helper-upper-teeth",
            "teeth_upper",
            linear([0.87, 0.83, 0.73]),
            1,
        ),
        (
            "helper-lower-teeth",
            "teeth_lower",
            linear([0.84, 0.81, 0.69]),
            1,
        ),
        ("helper-tongue", "tongue", linear([0.60, 0.16, 0.17]), 1),
    ] {
        let (mut p, _) = sub_poly(base, pos, |_| true, group(g)?);
        for _ in 0..steps {
            p = catmull_clark(&p);
        }
        prims.push(Prim {
            name: name.into(),
            colors: vec![colour; p.positions.len()],
            indices: p.triangles(),
            positions: p.positions,
            lid: None,
            jaw: None,
        });
    }
    for side in ["l", "r"] {
        let centre_y = if side == "l" {
            fr.eye_l.0.y
        } else {
            fr.eye_r.0.y
        };
        for n in ["1", "2"] {
            let g = format!("helper-{side}-eyelashes-{n}");
            let v = base.group_vertices(&g);
            let mean_y = v.iter().map(|&i| pos[i as usize].y).sum::<f32>() / v.len().max(1) as f32;
            // Only the upper lashes: the lower ones poke through the cheek when the lids move.
            if mean_y < centre_y {
                continue;
            }
            let (p, orig) = sub_poly(base, pos, |_| true, group(&g)?);
            prims.push(Prim {
                name: format!("eyelashes_{side}"),
                // Nearly black whatever the brows: a lash line.
                colors: vec![c_brow * Vec3::new(0.05, 0.03, 0.02); p.positions.len()],
                indices: p.triangles(),
                lid: Some(orig.iter().map(|&v| lid_of[v as usize]).collect()),
                jaw: None,
                positions: p.positions,
            });
        }
    }
    let triangles = prims.iter().map(|p| p.indices.len() / 3).sum();
    let extras = serde_json::json!({
        "source": "MakeHuman hm08 base mesh and targets (CC0), via the anny 0.6.2 wheel; built by facegreet cast import-makehuman",
        "id": r.id,
    });
    Ok(Built {
        glb: glb::write(&prims, "facegreet import-makehuman", extras),
        skin_of,
        skin_positions: skin.positions,
        triangles,
    })
}

/// Per base vertex, its jaw weight 0..1 from the jawOpen faceunit.
fn jaw_weights(assets: &Assets, base: &BaseMesh) -> Result<Vec<f32>> {
    let mut d = vec![Vec3::ZERO; base.positions.len()];
    assets.target("faceunits/jawOpen")?.apply(&mut d, 1.0);
    let peak = base
        .group_vertices("body")
        .iter()
        .map(|&i| d[i as usize].length())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    Ok(d.iter()
        .map(|v| {
            let w = (v.length() / (0.7 * peak)).min(1.0);
            if w < 0.03 {
                0.0
            } else {
                w
            }
        })
        .collect())
}

/// Per base vertex, its eyelid weight: + upper lid, − lower, from the eyeBlink faceunits.
fn lid_weights(assets: &Assets, base: &BaseMesh) -> Result<Vec<f32>> {
    let mut d = vec![Vec3::ZERO; base.positions.len()];
    for side in ["Left", "Right"] {
        assets
            .target(&format!("faceunits/eyeBlink{side}"))?
            .apply(&mut d, 1.0);
    }
    // The skin's margins set the scale (the lashes stick out and travel further).
    let body = base.group_vertices("body");
    let peak = |down: bool| {
        body.iter()
            .map(|&i| d[i as usize])
            .filter(|v| (v.y < 0.0) == down)
            .map(|v| v.length())
            .fold(0.0f32, f32::max)
    };
    let (up, lo) = (peak(true), peak(false));
    Ok(d.iter()
        .map(|v| {
            let m = v.length();
            // Under 5 % of the margin's travel is left still (the brows barely move in a
            // blink, and a rotation would carry them far).
            let w = if v.y < 0.0 {
                (m / up).min(1.0)
            } else {
                -(m / lo.max(1e-6)).min(1.0)
            };
            if w.abs() < 0.05 {
                0.0
            } else {
                w
            }
        })
        .collect())
}

/// Distance from `p` to the polyline `b`, and where along it (0 first point … 1 last).
fn polyline_distance(p: Vec3, b: &[Vec3; 3]) -> (f32, f32) {
    let mut best = (f32::MAX, 0.0);
    for k in 0..2 {
        let (a, c) = (b[k], b[k + 1]);
        let ab = c - a;
        let t = ((p - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
        let d = (a + ab * t - p).length();
        if d < best.0 {
            best = (d, (k as f32 + t) / 2.0);
        }
    }
    best
}

/// A UV sphere (ellipsoid radii `r`) round `c`: (positions, triangles).
fn sphere(c: Vec3, r: Vec3, around: usize, rings: usize) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    let mut idx = Vec::new();
    for i in 0..=rings {
        let a = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..around {
            let b = std::f32::consts::TAU * j as f32 / around as f32;
            p.push(c + Vec3::new(a.sin() * b.cos(), a.cos(), a.sin() * b.sin()) * r);
        }
    }
    for i in 0..rings {
        for j in 0..around {
            let (a, b) = (
                (i * around + j) as u32,
                (i * around + (j + 1) % around) as u32,
            );
            let (c2, d) = (a + around as u32, b + around as u32);
            idx.extend_from_slice(&[a, b, d, a, d, c2]);
        }
    }
    (p, idx)
}

/// An eyeball looking down +z: rings closest at the front so the pupil and the limbus are
/// crisp; the cornea bulges a little; pupil, iris (lighter near the pupil, a dark limbal ring)
/// and sclera as vertex colours.
fn eyeball(name: &str, (c, r): (Vec3, f32), iris: Vec3) -> Prim {
    const RINGS: [f32; 22] = [
        0.0, 4.0, 7.0, 9.5, 10.5, 11.5, 14.0, 17.0, 20.0, 23.0, 26.0, 28.5, 30.0, 34.0, 42.0, 55.0,
        70.0, 90.0, 115.0, 140.0, 165.0, 180.0,
    ];
    const AROUND: usize = 36;
    let mut positions = Vec::new();
    let mut colors = Vec::new();
    let sclera = linear([0.87, 0.85, 0.81]);
    for &a in &RINGS {
        let ar = a.to_radians();
        let bulge = if a < 30.0 {
            1.0 + 0.05 * (a / 30.0 * std::f32::consts::FRAC_PI_2).cos()
        } else {
            1.0
        };
        let col = if a < 10.5 {
            Vec3::splat(0.01)
        } else if a < 28.5 {
            let t = (a - 10.5) / 18.0;
            iris * (1.3 - 0.5 * t)
        } else if a < 30.0 {
            iris * 0.35
        } else {
            sclera.lerp(linear([0.79, 0.65, 0.62]), smoothstep(60.0, 120.0, a))
        };
        for j in 0..AROUND {
            let b = std::f32::consts::TAU * j as f32 / AROUND as f32;
            let d = Vec3::new(ar.sin() * b.cos(), ar.sin() * b.sin(), ar.cos());
            positions.push(c + d * r * bulge);
            // Radial streaks in the iris.
            let streak = if (10.5..28.5).contains(&a) {
                0.85 + 0.3 * noise(Vec3::new(j as f32, 0.0, 0.0), 1.0)
            } else {
                1.0
            };
            colors.push(col * streak);
        }
    }
    let mut indices = Vec::new();
    for i in 0..RINGS.len() - 1 {
        for j in 0..AROUND {
            let a = (i * AROUND + j) as u32;
            let b = (i * AROUND + (j + 1) % AROUND) as u32;
            let (c2, d) = (a + AROUND as u32, b + AROUND as u32);
            // Outward: the front pole looks down +z.
            indices.extend_from_slice(&[a, c2, d, a, d, b]);
        }
    }
    Prim {
        name: name.into(),
        positions,
        colors,
        indices,
        lid: None,
        jaw: None,
    }
}
