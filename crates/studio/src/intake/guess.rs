//! Where the face is and where its landmarks are, from the surface alone.
//!
//! 1. The front (`orient.rs`): of the four turns about +y, the one whose front view shows a
//!    face or a nose; then a turn part of the way, to the face's own symmetry.
//! 2. A full body keeps its head: the narrowest slab below the head (the neck) is found, and
//!    what is more than half a head below it is dropped.
//! 3. The midline profile gives the measured anchors: the nose tip (its maximum), the nasion
//!    (the first dip above it), the menton (where the chin has receded to the depth the mean
//!    face says) and the mouth slit (the dip nearest where the mean face puts it).
//! 4. Every other landmark comes from the mean of the landmark sets we have (the built-in cast
//!    and the hand-placed scan), mapped through those anchors, then put on the surface: front
//!    points by the front height field, cheek-bone, temple, jaw and ear points by the side
//!    height fields. Eyeballs, when the file has them, place the eye corners.
//!
//! The scale is set so the face (nasion to menton) is as tall as the mean face's, and the
//! report says so.

use super::height::{HeightField, View};
use super::orient::{centre_column, face_on, face_symmetry, orient};
use super::scene::Scene;
use super::{Kind, Refusal};
use facerig::landmarks::REQUIRED;
use facerig::Landmarks;
use glam::Vec3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// One landmark's first guess.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Guess {
    /// Landmark name.
    pub name: String,
    /// Model-space point (after orientation and scale).
    pub point: [f64; 3],
    /// 0..1: how much to trust it (measured on the surface > from the mean face).
    pub confidence: f32,
    /// How it was found.
    pub how: &'static str,
}

/// The outcome of [`place`].
pub(crate) struct Placed {
    pub(crate) guesses: Vec<Guess>,
    pub(crate) midline_x: f32,
    pub(crate) mouth_y: f32,
}

/// The mean face: each landmark in face units (origin at the nose tip's x and z, `u` the
/// piecewise height through menton 0, mouth line 1, nose tip 2, nasion 3; x and z over the
/// face height).
struct Template {
    points: BTreeMap<&'static str, [f64; 3]>,
    /// (nasion − nose tip) / face height.
    nasion_over_face: f64,
    /// (nose tip − mouth line) / (nose tip − menton).
    mouth_ratio: f64,
    /// (nose tip z − menton z) / face height.
    menton_depth: f64,
    /// The face height of the built-in cast (the scale uploads are brought to).
    face_height: f64,
}

fn anchors(lm: &Landmarks) -> [f64; 4] {
    [
        lm.get("menton").y,
        lm.get("mouth_line").y,
        lm.get("nose_tip").y,
        lm.get("nasion").y,
    ]
}

/// Height in anchor units (0 menton … 3 nasion), extended linearly beyond.
fn to_u(y: f64, a: &[f64; 4]) -> f64 {
    let seg = if y < a[1] {
        0
    } else if y < a[2] {
        1
    } else {
        2
    };
    let (y0, y1) = (a[seg], a[seg + 1]);
    seg as f64 + (y - y0) / (y1 - y0)
}

fn from_u(u: f64, a: &[f64; 4]) -> f64 {
    let seg = (u.floor().clamp(0.0, 2.0)) as usize;
    a[seg] + (u - seg as f64) * (a[seg + 1] - a[seg])
}

fn template() -> &'static Template {
    static T: OnceLock<Template> = OnceLock::new();
    T.get_or_init(|| {
        let mut sets: Vec<Landmarks> = facerig::characters::cast()
            .iter()
            .map(|c| facerig::characters::generate(c).landmarks)
            .collect();
        let cast_height = sets
            .iter()
            .map(|l| l.get("nasion").y - l.get("menton").y)
            .sum::<f64>()
            / sets.len() as f64;
        if let Ok(scan) = Landmarks::from_json(super::SCAN_LANDMARKS) {
            sets.push(scan);
        }
        let n = sets.len() as f64;
        let mut points = BTreeMap::new();
        for name in REQUIRED {
            let mut acc = [0.0; 3];
            for lm in &sets {
                let a = anchors(lm);
                let s = a[3] - a[0];
                let p = lm.get(name);
                let tip = lm.get("nose_tip");
                let x0 = lm.midline_x();
                acc[0] += (p.x - x0) / s / n;
                acc[1] += to_u(p.y, &a) / n;
                acc[2] += (p.z - tip.z) / s / n;
            }
            points.insert(name, acc);
        }
        let mean = |f: &dyn Fn(&Landmarks) -> f64| sets.iter().map(f).sum::<f64>() / n;
        Template {
            points,
            nasion_over_face: mean(&|l| {
                let a = anchors(l);
                (a[3] - a[2]) / (a[3] - a[0])
            }),
            mouth_ratio: mean(&|l| {
                let a = anchors(l);
                (a[2] - a[1]) / (a[2] - a[0])
            }),
            menton_depth: mean(&|l| {
                let a = anchors(l);
                (l.get("nose_tip").z - l.get("menton").z) / (a[3] - a[0])
            }),
            face_height: cast_height,
        }
    })
}

/// The kinds whose surface the landmarks lie on (not hair, clothes, lashes or hats).
fn face_kind(k: Kind) -> bool {
    matches!(k, Kind::Skin | Kind::Eye)
}

/// Orient, crop and scale the scene in place; guess the landmarks.
pub(crate) fn place(
    s: &mut Scene,
    changes: &mut Vec<String>,
    warnings: &mut Vec<String>,
) -> Result<Placed, Refusal> {
    let kinds = s.kinds.clone();
    let keep_face = |i: usize| face_kind(kinds[i]);
    if !(0..s.positions.len()).any(keep_face) {
        return Err(Refusal::NotAFace(
            "every part is hair, clothes or accessories: there is no skin".into(),
        ));
    }
    // 2. The head of a full body (before the front is chosen: a body's arms confuse it).
    crop_to_head(s, changes)?;
    let kinds = s.kinds.clone();
    let keep_face = |i: usize| face_kind(kinds[i]);
    // 1. The front, then a turn part of the way (orient.rs).
    let mut finder = vision::face::FaceFinder::new().ok();
    orient(s, &keep_face, &mut finder, changes, warnings)?;
    // 3. The midline profile.
    let t = template();
    let front = HeightField::new(&s.positions, &s.indices, &keep_face, View::Front, 240)
        .ok_or_else(|| Refusal::NotAFace("the front of the head is empty".into()))?;
    // Where the detector sees the face (rows, centre column), if it does.
    let face_box = face_on(&front, &mut finder);
    let mid = match face_box {
        // The nose is the most prominent point of the face the detector saw (the middle of
        // its box); a face turned a little keeps its nose off the model's symmetry plane.
        Some((bottom, top_row, cx)) => {
            let span = top_row - bottom;
            let (r0, r1) = (
                (bottom + 0.2 * span) as usize,
                (top_row - 0.25 * span) as usize,
            );
            let (c0, c1) = (
                (cx - 0.25 * span).max(0.0) as usize,
                (cx + 0.25 * span) as usize,
            );
            let mut best = (f32::MIN, cx as usize);
            for r in r0..=r1.min(front.h - 1) {
                for c in c0..=c1.min(front.w - 1) {
                    let d = front.depth[r * front.w + c];
                    if !d.is_nan() && d > best.0 {
                        best = (d, c);
                    }
                }
            }
            // Then the symmetry plane of the face itself, near that point.
            face_symmetry(
                &front,
                best.1,
                r0,
                r1.min(front.h - 1),
                (0.2 * span) as usize,
            )
        }
        None => centre_column(&front),
    };
    let x0 = front.origin.0 + (mid as f32 + 0.0) * front.cell;
    let prof: Vec<Option<f32>> = (0..front.h)
        .map(|y| {
            (mid.saturating_sub(1)..=(mid + 1).min(front.w - 1))
                .filter_map(|x| {
                    front
                        .depth
                        .get(y * front.w + x)
                        .copied()
                        .filter(|d| !d.is_nan())
                })
                .reduce(f32::max)
        })
        .collect();
    let row_y = |r: usize| front.origin.1 + r as f32 * front.cell;
    let top = front.h - 1;
    // The nose tip is sought in the face the detector saw (its box spans brows to chin), else
    // in the middle three fifths of the model.
    let (lo_r, hi_r) = match face_box {
        Some((bottom, top_row, _)) => {
            let span = top_row - bottom;
            (
                (bottom + 0.2 * span).max(0.0) as usize,
                ((top_row - 0.2 * span).max(0.0) as usize).min(top),
            )
        }
        None => (front.h / 5, 4 * front.h / 5),
    };
    let tip_r = (lo_r..hi_r)
        .filter_map(|r| prof[r].map(|d| (r, d)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, _)| r)
        .ok_or_else(|| Refusal::NotAFace("no midline surface".into()))?;
    let tip_z = prof[tip_r].unwrap_or(0.0);
    // Nasion: the first dip above the tip (smoothed over 5 rows), that the profile rises out of
    // again by a little: a woman's glabella stands out of the dip by under a millimetre
    // (MakeHuman's adult women: 0.9 mm), so the rise asked is 0.4 % of the height above the tip
    // plus a quarter cell (was 1 % plus half a cell, which refused them).
    let smooth = |r: usize| -> Option<f32> {
        let v: Vec<f32> = (r.saturating_sub(2)..=(r + 2).min(top))
            .filter_map(|k| prof[k])
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f32>() / v.len() as f32)
    };
    let mut nasion_r = None;
    let mut lowest = (tip_z, tip_r);
    for r in tip_r + 1..=top {
        let Some(d) = smooth(r) else { break };
        if d < lowest.0 {
            lowest = (d, r);
        } else if d > lowest.0
            + 0.004 * (row_y(r) - row_y(tip_r)).max(front.cell)
            + 0.25 * front.cell
        {
            nasion_r = Some(lowest.1);
            break;
        }
    }
    let nasion_r = nasion_r.ok_or_else(|| {
        Refusal::NotAFace(
            "above the nose the profile never dips and rises again: no bridge of the nose or brow"
                .into(),
        )
    })?;
    let nasion = Vec3::new(x0, row_y(nasion_r), prof[nasion_r].unwrap_or(tip_z));
    let tip = Vec3::new(x0, row_y(tip_r), tip_z);
    let mut face = (nasion.y - tip.y) / t.nasion_over_face as f32;
    // Menton: going down from the tip, where the profile has receded to the mean face's depth
    // (or ends).
    let want = tip.z - t.menton_depth as f32 * face;
    let expect = nasion.y - face;
    let mut menton_r = None;
    let mut r = tip_r;
    while r > 0 {
        r -= 1;
        let y = row_y(r);
        if y > expect + 0.25 * face {
            continue;
        }
        match prof[r] {
            Some(d) if d < want => {
                menton_r = Some(r);
                break;
            }
            None => {
                menton_r = Some(r + 1);
                break;
            }
            _ => {}
        }
        if y < expect - 0.3 * face {
            break;
        }
    }
    let menton_conf;
    let menton_y = match menton_r {
        Some(r) => {
            menton_conf = 0.6;
            row_y(r)
        }
        None => {
            menton_conf = 0.3;
            warnings.push(
                "the chin's underside was not found; the menton is where the mean face puts it"
                    .into(),
            );
            expect
        }
    };
    face = nasion.y - menton_y;
    // Mouth slit: the dip of the profile nearest the mean face's mouth line.
    let m_expect = tip.y - t.mouth_ratio as f32 * (tip.y - menton_y);
    let mut mouth = (m_expect, 0.35f32);
    let mut best_d = f32::MAX;
    for (r, here) in prof.iter().enumerate().take(tip_r).skip(1) {
        let y = row_y(r);
        if (y - m_expect).abs() > 0.09 * face {
            continue;
        }
        let (Some(a), Some(b), Some(c)) = (smooth(r - 1), *here, smooth(r + 1)) else {
            continue;
        };
        if b <= a && b <= c && (y - m_expect).abs() < best_d {
            best_d = (y - m_expect).abs();
            mouth = (y, 0.7);
        }
    }
    // A human face (nasion to menton) is 60–100 % as tall as the head is wide; a rivet on a
    // robot's helmet or a bump on a ball makes a "face" a few per cent of it.
    // The head's width at the nose (shoulders and arms below do not count).
    let has = |x: usize| !front.depth[tip_r * front.w + x].is_nan();
    let (mut l, mut r) = (mid, mid);
    while l > 0 && has(l - 1) {
        l -= 1;
    }
    while r + 1 < front.w && has(r + 1) {
        r += 1;
    }
    let head_w = (r - l + 1) as f32 * front.cell;
    let ratio = face / head_w;
    // The nose: how far it stands out of the cheeks a third of a face either side, and how
    // wide it is where it has fallen a tenth of a face below its tip.
    let row = |x: usize| {
        front
            .depth
            .get(tip_r * front.w + x)
            .copied()
            .filter(|d| !d.is_nan())
    };
    let off = ((0.3 * face) / front.cell) as usize;
    let cheeks = mid
        .checked_sub(off)
        .and_then(row)
        .unwrap_or(f32::MIN)
        .max(row(mid + off).unwrap_or(f32::MIN));
    let stand_out = (tip_z - cheeks) / face;
    let mut half = 0usize;
    while half < front.w && row(mid + half).is_some_and(|d| d > tip_z - 0.1 * face) {
        half += 1;
    }
    let nose_w = 2.0 * half as f32 * front.cell / face;
    // Measured on the cast, the scan and their variants: stand-out 0.26–0.29, width 0.22–0.30
    // of a face; the robot's side "nose" (a disc) 0.04 and 0.79. Half and double of the human
    // range are the bounds.
    if stand_out < 0.12 || nose_w > 0.6 {
        return Err(Refusal::NotAFace(format!(
            "what stands out on the midline is not a nose (it rises {:.0} % of a face above the cheeks \
             and is {:.0} % of a face wide, where a nose rises 25–30 % and is 20–30 % wide): \
             this head has no human face to rig (a robot, a mask, a helmet?)",
            100.0 * stand_out,
            100.0 * nose_w
        )));
    }
    if !(0.35..=1.6).contains(&ratio) {
        return Err(Refusal::NotAFace(format!(
            "the nose, mouth and chin found span {:.0} % of the head's width, where a human face spans 60–100 %: \
             this head has no human face to rig (a robot, a mask, a helmet?)",
            100.0 * ratio
        )));
    }
    let a = [
        menton_y as f64,
        mouth.0 as f64,
        tip.y as f64,
        nasion.y as f64,
    ];
    if !(a[0] < a[1] && a[1] < a[2] && a[2] < a[3]) {
        return Err(Refusal::NotAFace(
            "the nose, mouth and chin found are not in order from top to bottom".into(),
        ));
    }
    // 4. Scale to the cast's face height (the rig's defaults are tuned there).
    let k = (t.face_height / f64::from(face)) as f32;
    if !(0.999..=1.001).contains(&k) {
        for p in &mut s.positions {
            *p *= k;
        }
        changes.push(format!(
            "scaled ×{k:.3}: its face (nasion to menton) was {face:.3} units tall, the cast's are {:.3}",
            t.face_height
        ));
    }
    let a = a.map(|v| v * f64::from(k));
    let x0 = x0 * k;
    let tip = tip * k;
    let face = face * k;
    let front = HeightField::new(&s.positions, &s.indices, &keep_face, View::Front, 240)
        .ok_or_else(|| Refusal::NotAFace("the front of the head is empty".into()))?;
    let left = HeightField::new(&s.positions, &s.indices, &keep_face, View::Left, 200);
    let right = HeightField::new(&s.positions, &s.indices, &keep_face, View::Right, 200);
    let measured: [(&str, f64, f32, &'static str); 4] = [
        (
            "nose_tip",
            a[2],
            0.9,
            "the most prominent point of the midline",
        ),
        ("nasion", a[3], 0.8, "the dip of the midline above the nose"),
        (
            "mouth_line",
            a[1],
            mouth.1,
            "the dip of the midline between the lips",
        ),
        ("menton", a[0], menton_conf, "where the chin turns under"),
    ];
    // Eyeballs, when there are some: their centres and sizes place the eye corners.
    let eyes = eyeballs(s, x0);
    let mut guesses = Vec::new();
    for name in REQUIRED {
        let tp = t.points[name];
        let lateral = ["zygion", "jaw_angle", "temple", "ear"]
            .iter()
            .any(|p| name.starts_with(p));
        let mut how = "from the mean face, put on the surface";
        let mut conf = 0.5;
        let mut y = from_u(tp[1], &a) as f32;
        let mut x = x0 + tp[0] as f32 * face;
        if let Some((_, _, c, h)) = measured.iter().find(|m| m.0 == name) {
            conf = *c;
            how = h;
            y = from_u(tp[1].round(), &a) as f32;
            x = x0;
        }
        if let Some((l, r, rad)) = eyes {
            let (c, sign) = if name.ends_with("_l") {
                (l, 1.0)
            } else {
                (r, -1.0)
            };
            if name.starts_with("eye_inner") || name.starts_with("eye_outer") {
                let out = if name.starts_with("eye_outer") {
                    1.0
                } else {
                    -1.0
                };
                x = c.x + sign * out * 0.95 * rad;
                y = c.y;
                conf = 0.75;
                how = "from the eyeball's centre and size";
            }
        }
        let p = if lateral {
            let z = tip.z + tp[2] as f32 * face;
            let field = if name.ends_with("_l") {
                left.as_ref()
            } else {
                right.as_ref()
            };
            match field.and_then(|f| {
                let (pa, pb) = f.ab(Vec3::new(x, y, z));
                f.point(pa, pb)
            }) {
                Some(p) => {
                    conf = 0.55;
                    how = "from the mean face, put on the side of the head";
                    p
                }
                None => {
                    conf = 0.2;
                    how = "from the mean face (no surface there)";
                    Vec3::new(x, y, z)
                }
            }
        } else {
            match front.point(x, y) {
                Some(p) => p,
                None => {
                    conf = conf.min(0.2);
                    how = "from the mean face (no surface there)";
                    Vec3::new(x, y, tip.z + tp[2] as f32 * face)
                }
            }
        };
        guesses.push(Guess {
            name: name.to_string(),
            point: [f64::from(p.x), f64::from(p.y), f64::from(p.z)],
            confidence: conf,
            how,
        });
    }
    // Sides must be on their sides of the midline (the checked set insists).
    for g in &mut guesses {
        let side = if g.name.ends_with("_l") {
            1.0
        } else if g.name.ends_with("_r") {
            -1.0
        } else {
            0.0
        };
        if side != 0.0 && (g.point[0] - f64::from(x0)) * side <= 0.0 {
            g.point[0] = f64::from(x0) + side * 0.05 * f64::from(face);
            g.confidence = 0.1;
        }
    }
    Ok(Placed {
        guesses,
        midline_x: x0,
        mouth_y: a[1] as f32,
    })
}

/// The eyeballs' centres (subject's left, right) and radius, when the file has eye parts on
/// both sides of the midline.
fn eyeballs(s: &Scene, x0: f32) -> Option<(Vec3, Vec3, f32)> {
    let mut l = (Vec3::ZERO, 0usize, f32::MAX, f32::MIN);
    let mut r = (Vec3::ZERO, 0usize, f32::MAX, f32::MIN);
    for (p, k) in s.positions.iter().zip(&s.kinds) {
        if *k != Kind::Eye {
            continue;
        }
        let e = if p.x >= x0 { &mut l } else { &mut r };
        e.0 += *p;
        e.1 += 1;
        e.2 = e.2.min(p.x);
        e.3 = e.3.max(p.x);
    }
    if l.1 < 8 || r.1 < 8 {
        return None;
    }
    let rad = 0.25 * ((l.3 - l.2) + (r.3 - r.2));
    Some((l.0 / l.1 as f32, r.0 / r.1 as f32, rad))
}

/// A full body keeps its head, neck and a little of the shoulders: when the skin is much
/// taller than its top is wide, the narrowest slab below the head is the neck, and whatever is
/// more than half a head below it goes.
fn crop_to_head(s: &mut Scene, changes: &mut Vec<String>) -> Result<(), Refusal> {
    let skin: Vec<Vec3> = s
        .positions
        .iter()
        .zip(&s.kinds)
        .filter(|(_, k)| face_kind(**k))
        .map(|(p, _)| *p)
        .collect();
    let (ymin, ymax) = skin
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let tall = ymax - ymin;
    let slabs = 120usize;
    let mut width = vec![(f32::MAX, f32::MIN); slabs];
    for p in &skin {
        let i = (((ymax - p.y) / tall) * (slabs - 1) as f32) as usize;
        let w = &mut width[i.min(slabs - 1)];
        *w = (w.0.min(p.x), w.1.max(p.x));
    }
    let wid = |i: usize| (width[i].1 - width[i].0).max(0.0);
    let slab_h = tall / slabs as f32;
    // A head is about as tall as it is wide; a standing body is seven or eight heads tall.
    let top_w = (0..slabs / 10).map(wid).fold(0.0, f32::max);
    if top_w <= 0.0 || tall < 3.0 * top_w {
        return Ok(());
    }
    // The neck: the narrowest slab from 0.7 to 2 head widths below the top.
    let from = ((0.7 * top_w) / slab_h) as usize;
    let to = (((2.0 * top_w) / slab_h) as usize).min(slabs - 1);
    let Some(neck) = (from..=to)
        .filter(|&i| wid(i) > 0.0)
        .min_by(|&a, &b| wid(a).total_cmp(&wid(b)))
    else {
        return Ok(());
    };
    let head_h = neck as f32 * slab_h;
    let cut = ymax - head_h * 1.5;
    let keep: Vec<bool> = s.positions.iter().map(|p| p.y >= cut).collect();
    let before = s.indices.len() / 3;
    let mut tri = Vec::with_capacity(s.indices.len());
    for t in s.indices.chunks_exact(3) {
        if t.iter().all(|&i| keep[i as usize]) {
            tri.extend_from_slice(t);
        }
    }
    // Compact the vertices.
    let mut map = vec![u32::MAX; s.positions.len()];
    let mut next = 0u32;
    for &i in &tri {
        if map[i as usize] == u32::MAX {
            map[i as usize] = next;
            next += 1;
        }
    }
    let n = next as usize;
    let mut pos = vec![Vec3::ZERO; n];
    let mut col = vec![Vec3::ZERO; n];
    let mut kin = vec![Kind::Skin; n];
    let mut lid = vec![0.0; n];
    let mut jaw = vec![0.0; n];
    for (old, &new) in map.iter().enumerate() {
        if new != u32::MAX {
            pos[new as usize] = s.positions[old];
            col[new as usize] = s.colors[old];
            kin[new as usize] = s.kinds[old];
            lid[new as usize] = s.lid.get(old).copied().unwrap_or(0.0);
            jaw[new as usize] = s.jaw.get(old).copied().unwrap_or(0.0);
        }
    }
    for p in &mut s.parts {
        let range = p.first_vertex..p.first_vertex + p.vertices;
        p.triangles = tri
            .chunks_exact(3)
            .filter(|t| range.contains(&(t[0] as usize)))
            .count();
    }
    s.parts.retain(|p| p.triangles > 0);
    s.indices = tri.iter().map(|&i| map[i as usize]).collect();
    s.positions = pos;
    s.colors = col;
    s.kinds = kin;
    s.lid = lid;
    s.jaw = jaw;
    if s.indices.is_empty() {
        return Err(Refusal::NotAFace("nothing is left above the neck".into()));
    }
    changes.push(format!(
        "kept the head of a full body: {} of {before} triangles, cut {:.0} % of the height below the top",
        s.indices.len() / 3,
        100.0 * (ymax - cut) / tall
    ));
    Ok(())
}
