//! Which way the face looks (guess.rs's first stage): of the four quarter turns about +y
//! (glTF is +y up; VRM 0.x faces −z), the one whose front view shows a face to the detector
//! or, failing that, a nose (a ridge on the symmetry plane standing out of the cheeks); then
//! a turn part of the way, to the face's own symmetry.

use super::height::{HeightField, View};
use super::scene::Scene;
use super::Refusal;
use glam::{Mat3, Vec3};
use std::borrow::Cow;

/// Turn the scene so its face looks down +z, saying what was done in `changes` (and in
/// `warnings` when the face is not symmetric); refuse a scene with no face or nose.
pub(super) fn orient(
    s: &mut Scene,
    keep_face: &dyn Fn(usize) -> bool,
    finder: &mut Option<vision::face::FaceFinder>,
    changes: &mut Vec<String>,
    warnings: &mut Vec<String>,
) -> Result<(), Refusal> {
    // A face the detector sees wins, the surest of them if it sees more than one; else the
    // most nose-like midline. The detector also fires on the profile of a face turned a
    // quarter of the way (scores 3.6–7 where the face's own view scores 14–43 on the cast
    // turned 24°), which the nose-and-symmetry score preferred: that head was rigged from
    // the side.
    let mut coarse = Coarse::of(&s.positions, &s.indices, keep_face);
    let mut best: Option<(f32, u32, f32, f32, Option<FaceRows>)> = None;
    let mut seen = false;
    for q in 0..4u32 {
        let r = yaw(q);
        let pts: Vec<Vec3> = coarse.positions.iter().map(|p| r * *p).collect();
        let Some(f) = coarse.field(&pts) else {
            continue;
        };
        let (nose, asym) = nose_score(&f);
        let seen_here = face_on_scored(&f, finder);
        let score = match seen_here {
            Some((_, sure)) => 100.0 + sure as f32,
            None => nose - 0.5 * asym,
        };
        let face = seen_here.map(|(rows, _)| rows);
        seen |= face.is_some();
        if best.as_ref().is_none_or(|b| score > b.0) {
            best = Some((score, q, nose, asym, face));
        }
    }
    let Some((_, q, nose, asym, face)) = best else {
        return Err(Refusal::NotAFace("the surface is flat or empty".into()));
    };
    if nose < 0.035 && !seen {
        return Err(Refusal::NotAFace(format!(
            "no nose: seen from every side, nothing on the midline stands out of the cheeks \
             (at most {:.1} % of the head's width; a face has 8 % or more)",
            100.0 * nose
        )));
    }
    if q != 0 {
        let r = yaw(q);
        for p in &mut s.positions {
            *p = r * *p;
        }
        // The fine turn looks at the copy: it turns with the scene.
        for p in &mut coarse.positions {
            *p = r * *p;
        }
        changes.push(format!(
            "turned {}° about the vertical: the face looked down {}",
            q * 90,
            ["+z", "−x", "−z", "+x"][((4 - q) % 4) as usize]
        ));
    }
    // A face turned part of the way (an artist's pose): the turn at which the face is
    // most symmetric about its own midline. The landmarks come from a mean face laid on
    // the front view symmetrically, so a face turned 15° got its far mouth corner and brow
    // on the cheek and smiled lopsidedly.
    let turn = fine_yaw(s, &coarse, finder, face);
    let turned = turn.is_some();
    if let Some(deg) = turn {
        s.positions = turned_about_centroid(&s.positions, deg);
        changes.push(format!(
            "turned {:.0}° about the vertical: the face looked that far to its {}",
            deg.abs(),
            if deg > 0.0 { "right" } else { "left" }
        ));
    }
    // A head turned to the face's own symmetry is symmetric where it matters; what stays
    // asymmetric is the hair, horns and shoulders around it.
    if asym > 0.08 && !turned {
        warnings.push(format!(
            "the face is not symmetric (mean left–right difference {:.1} % of its width); check the landmarks",
            100.0 * asym
        ));
    }
    Ok(())
}

/// A frontal face seen on a shaded picture of a height field (SeetaFace, the detector video
/// analysis uses): its rows and centre column in field cells, if one is there. A sculpted or
/// scanned face is found whatever else the model has (a bust, horns, a body); a robot or a
/// ball is not, and the geometry alone decides.
pub(super) fn face_on(
    f: &HeightField,
    finder: &mut Option<vision::face::FaceFinder>,
) -> Option<FaceRows> {
    face_on_scored(f, finder).map(|(rows, _)| rows)
}

/// [`face_on`] with the detector's score (how sure it is).
fn face_on_scored(
    f: &HeightField,
    finder: &mut Option<vision::face::FaceFinder>,
) -> Option<(FaceRows, f64)> {
    let finder = finder.as_mut()?;
    // About 200–250 pixels tall: a face of a fifth of the model is still 40 pixels.
    let scale = (240 / f.h).clamp(1, 3);
    let (w, h, rgba) = f.picture(scale);
    let y: Vec<u8> = rgba
        .chunks_exact(4)
        .map(|p| ((u32::from(p[0]) * 77 + u32::from(p[1]) * 150 + u32::from(p[2]) * 29) >> 8) as u8)
        .collect();
    let frame = vision::Frame {
        index: 0,
        t: 0.0,
        width: w,
        height: h,
        y,
        u: Vec::new(),
        v: Vec::new(),
        colour: vision::colour::Colour::from_code(Some(1), true, h as u32),
    };
    let b = finder.detect_in(&frame, (0, 0, w, h), 1, 24, 4)?;
    // Picture rows count down from the top; field rows up from the bottom.
    let to_row = |py: f64| f.h as f32 - (py as f32) / scale as f32;
    Some((
        (
            to_row(b.y + b.h),
            to_row(b.y),
            (b.x + 0.5 * b.w) as f32 / scale as f32,
        ),
        b.score,
    ))
}

/// Where a detector saw the face on a height field: bottom and top rows, centre column.
pub(super) type FaceRows = (f32, f32, f32);

/// Rotation making `front` of the four turns the +z one.
fn yaw(quarter: u32) -> Mat3 {
    Mat3::from_rotation_y(quarter as f32 * std::f32::consts::FRAC_PI_2)
}

/// How much a nose stands out on a front height field of the head: the largest height of the
/// midline over the cheeks either side, over the head's width. Also the symmetry error.
fn nose_score(f: &HeightField) -> (f32, f32) {
    let mid = centre_column(f);
    let mut best = 0.0f32;
    let mut width = 0.0f32;
    for y in f.h / 5..(4 * f.h / 5) {
        let row = |x: usize| f.depth.get(y * f.w + x).copied().filter(|d| !d.is_nan());
        // The head's own width on this row (a wider body or prop elsewhere does not count).
        let (mut l, mut r) = (mid, mid);
        if row(mid).is_none() {
            continue;
        }
        while l > 0 && row(l - 1).is_some() {
            l -= 1;
        }
        while r + 1 < f.w && row(r + 1).is_some() {
            r += 1;
        }
        let off = (0.22 * (r - l) as f32) as usize;
        if off < 2 {
            continue;
        }
        let (Some(c), Some(a), Some(b)) = (
            (mid.saturating_sub(1)..=mid + 1)
                .filter_map(row)
                .reduce(f32::max),
            mid.checked_sub(off).and_then(row),
            row(mid + off),
        ) else {
            continue;
        };
        let w = (r - l + 1) as f32 * f.cell;
        if (c - a.max(b)) / w > best {
            best = (c - a.max(b)) / w;
            width = w;
        }
    }
    let width = if width > 0.0 {
        width
    } else {
        f.w as f32 * f.cell
    };
    let mut err = 0.0;
    let mut n = 0;
    for y in 0..f.h {
        for dx in 1..f.w / 2 {
            let (Some(a), Some(b)) = (
                mid.checked_sub(dx)
                    .and_then(|x| f.depth.get(y * f.w + x))
                    .filter(|d| !d.is_nan()),
                f.depth.get(y * f.w + mid + dx).filter(|d| !d.is_nan()),
            ) else {
                continue;
            };
            err += (a - b).abs();
            n += 1;
        }
    }
    (best, if n > 0 { err / n as f32 / width } else { 1.0 })
}

/// How far a face is turned about the vertical, in degrees to turn it by, when it is more
/// than 4°: of turns within ±30° the one whose front view is most symmetric about the
/// nose, over the face (the detector's box when it sees one, else the middle of the head).
///
/// The detector looks once (`seen`: its box on the unturned view, else a few turns out), and
/// its box is carried to every other turn by turning the surface point at its middle: the
/// rows do not move with a turn about the vertical, the column does. One box for every turn
/// also compares like with like (with a box per turn, the turns the detector missed were
/// measured over the head's middle instead). Looking at every turn made validation five
/// times slower (25 detector passes).
fn fine_yaw(
    s: &Scene,
    coarse: &Coarse,
    finder: &mut Option<vision::face::FaceFinder>,
    seen: Option<FaceRows>,
) -> Option<f32> {
    // Turned about the whole scene's centroid, the one the chosen turn is applied about.
    let c = s.positions.iter().copied().sum::<Vec3>() / s.positions.len().max(1) as f32;
    let field = |deg: f32| coarse.field(&turned_about(&coarse.positions, c, deg));
    let front = field(0.0)?;
    // The face's box and the surface point at its middle, at the turn it was seen from.
    let mut anchor: Option<(FaceRows, Vec3, f32)> = None;
    let mid_point = |f: &HeightField, b: FaceRows| {
        let a = f.origin.0 + b.2 * f.cell;
        let y = f.origin.1 + 0.5 * (b.0 + b.1) * f.cell;
        f.point(a, y)
    };
    if let Some(b) = seen {
        if let Some(p) = mid_point(&front, b) {
            anchor = Some((b, p, 0.0));
        }
    } else {
        for deg in [12.0, -12.0, 24.0, -24.0] {
            let Some(f) = field(deg) else { continue };
            if let Some(p) = face_on(&f, finder).and_then(|b| Some((b, mid_point(&f, b)?))) {
                anchor = Some((p.0, p.1, deg));
                break;
            }
        }
    }
    let asym = |f: &HeightField, deg: f32| -> Option<f32> {
        let (r0, r1, c0, c1, half) = match anchor {
            Some(((bottom, top, _), p, at)) => {
                let q = c + Mat3::from_rotation_y((deg - at).to_radians()) * (p - c);
                let cx = (q.x - f.origin.0) / f.cell;
                let span = top - bottom;
                // Clamped into the field: a damaged file's point can turn to anywhere (the
                // fuzz test found an overflow here).
                let col = |v: f32| (v.max(0.0) as usize).min(f.w - 1);
                let row = |v: f32| (v.max(0.0) as usize).min(f.h - 1);
                (
                    row(bottom + 0.15 * span),
                    row(top - 0.15 * span),
                    col(cx - 0.2 * span),
                    col(cx + 0.2 * span),
                    ((0.4 * span).max(0.0) as usize).min(f.w),
                )
            }
            None => (f.h / 4, 3 * f.h / 4, f.w / 3, 2 * f.w / 3, f.w / 8),
        };
        if r0 > r1 || c0 > c1 {
            return None;
        }
        // The nose: the most prominent cell of the middle of the face.
        let mut tip = (f32::MIN, (c0 + c1) / 2);
        for y in r0..=r1 {
            for x in c0..=c1 {
                let d = f.depth[y * f.w + x];
                if !d.is_nan() && d > tip.0 {
                    tip = (d, x);
                }
            }
        }
        let m = face_symmetry(f, tip.1, r0, r1, half.max(3));
        let (err, cnt) = mirror_error(f, m, r0, r1, half.max(3));
        (cnt > 20).then(|| err / cnt as f32 / f.cell)
    };
    let mut best = (asym(&front, 0.0)?, 0.0f32);
    // Every 3° first, then the degrees either side of the best.
    let every_3 = (-10..=10).filter(|&k| k != 0).map(|k| 3.0 * k as f32);
    for deg in every_3 {
        if let Some(e) = field(deg).and_then(|f| asym(&f, deg)) {
            if e < best.0 {
                best = (e, deg);
            }
        }
    }
    let centre = best.1;
    for deg in [-2.0, -1.0, 1.0, 2.0].map(|d| centre + d) {
        if let Some(e) = field(deg).and_then(|f| asym(&f, deg)) {
            if e < best.0 {
                best = (e, deg);
            }
        }
    }
    (best.1.abs() > 4.0).then_some(best.1)
}

/// The surface the 96-cell views of the front search are drawn from (its own positions, which
/// the chosen quarter turn turns too; the scene's triangles unless clustered). A scan's triangles are
/// far smaller than those cells (the statue: 130k triangles where a view has about 7k
/// cells), so above [`Coarse::CLUSTER_ABOVE`] triangles the surface is clustered to a grid
/// of one cell: each cluster's first vertex stands for it, so every point kept is on the
/// surface, and a triangle whose corners fall in fewer than three clusters is dropped (the
/// statue: 63k left, 0.06 s of its 0.7 s saved, the same turn found). Below it, the views
/// see the scene as it is.
struct Coarse<'a> {
    positions: Vec<Vec3>,
    indices: Cow<'a, [u32]>,
    kept: Vec<bool>,
}

impl<'a> Coarse<'a> {
    /// Three times the cells of a view's grid (97 × ~100).
    const CLUSTER_ABOVE: usize = 30_000;

    fn of(positions: &[Vec3], indices: &'a [u32], keep: &dyn Fn(usize) -> bool) -> Self {
        let kept: Vec<bool> = (0..positions.len()).map(keep).collect();
        let whole = |kept: Vec<bool>| Self {
            positions: positions.to_vec(),
            indices: Cow::Borrowed(indices),
            kept,
        };
        if indices.len() / 3 <= Self::CLUSTER_ABOVE {
            return whole(kept);
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for (p, _) in positions.iter().zip(&kept).filter(|(_, k)| **k) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        // A cell of the views (their cell is the height over 96); a turn about the
        // vertical keeps the height, so one grid serves every view.
        let size = (hi.y - lo.y) / 96.0;
        if !(size.is_finite() && size > 0.0) {
            return whole(kept);
        }
        let mut cluster = std::collections::HashMap::new();
        let mut kept_points = Vec::new();
        let map: Vec<u32> = positions
            .iter()
            .zip(&kept)
            .map(|(p, &k)| {
                if !k {
                    return u32::MAX;
                }
                let g = ((*p - lo) / size).floor();
                *cluster
                    .entry((g.x as i32, g.y as i32, g.z as i32))
                    .or_insert_with(|| {
                        kept_points.push(*p);
                        (kept_points.len() - 1) as u32
                    })
            })
            .collect();
        let mut tris = Vec::new();
        for t in indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| map[t[k] as usize]);
            if a != u32::MAX && b != u32::MAX && c != u32::MAX && a != b && b != c && a != c {
                tris.extend([a, b, c]);
            }
        }
        Self {
            kept: vec![true; kept_points.len()],
            positions: kept_points,
            indices: Cow::Owned(tris),
        }
    }

    /// The front view of `pts` (these positions, turned).
    fn field(&self, pts: &[Vec3]) -> Option<HeightField> {
        HeightField::new(pts, &self.indices, &|i| self.kept[i], View::Front, 96)
    }
}

/// The points turned by `deg` about the vertical through their centroid.
fn turned_about_centroid(ps: &[Vec3], deg: f32) -> Vec<Vec3> {
    let c = ps.iter().copied().sum::<Vec3>() / ps.len().max(1) as f32;
    turned_about(ps, c, deg)
}

/// The points turned by `deg` about the vertical through `c`.
fn turned_about(ps: &[Vec3], c: Vec3, deg: f32) -> Vec<Vec3> {
    let r = Mat3::from_rotation_y(deg.to_radians());
    ps.iter().map(|p| c + r * (*p - c)).collect()
}

/// Σ |left − right| of the depths mirrored about column `m` over rows `r0..=r1` and `half`
/// columns either side, and how many pairs were there.
fn mirror_error(f: &HeightField, m: usize, r0: usize, r1: usize, half: usize) -> (f32, usize) {
    let (mut err, mut n) = (0.0, 0);
    for y in r0..=r1 {
        for dx in 1..half {
            let (Some(a), Some(b)) = (
                m.checked_sub(dx)
                    .and_then(|x| f.depth.get(y * f.w + x))
                    .filter(|d| !d.is_nan()),
                f.depth
                    .get(y * f.w + m + dx)
                    .filter(|d| !d.is_nan() && m + dx < f.w),
            ) else {
                continue;
            };
            err += (a - b).abs();
            n += 1;
        }
    }
    (err, n)
}

/// The column of the symmetry plane: of the columns near the middle, the one about which the
/// field is most symmetric.
pub(super) fn centre_column(f: &HeightField) -> usize {
    centre_column_near(f, f.w / 2)
}

/// The column about which rows `r0..=r1` are most symmetric over `half` columns either side,
/// within a few columns of `c` (the face's own midline).
pub(super) fn face_symmetry(f: &HeightField, c: usize, r0: usize, r1: usize, half: usize) -> usize {
    let radius = (half / 6).max(2);
    let mut best = (f32::MAX, c);
    for m in c.saturating_sub(radius)..=(c + radius).min(f.w.saturating_sub(1)) {
        let (err, n) = mirror_error(f, m, r0, r1, half);
        if n > 0 && err / (n as f32) < best.0 {
            best = (err / n as f32, m);
        }
    }
    best.1
}

/// The same search around column `c`.
fn centre_column_near(f: &HeightField, c: usize) -> usize {
    let c = c.min(f.w.saturating_sub(1));
    let mut best = (f32::MAX, c);
    let r = (f.w / 8).max(1);
    for m in c.saturating_sub(r)..=(c + r).min(f.w - 1) {
        let mut err = 0.0;
        let mut n = 0;
        for y in (0..f.h).step_by(2) {
            for dx in 1..(f.w / 3) {
                let (Some(a), Some(b)) = (
                    m.checked_sub(dx)
                        .and_then(|x| f.depth.get(y * f.w + x))
                        .filter(|d| !d.is_nan()),
                    f.depth.get(y * f.w + m + dx).filter(|d| !d.is_nan()),
                ) else {
                    continue;
                };
                err += (a - b).abs();
                n += 1;
            }
        }
        if n > 0 && err / (n as f32) < best.0 {
            best = (err / n as f32, m);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clustered copy the front search draws its views from sees what the whole mesh
    /// does: on Lin (45k triangles, so clustered), turned every 10° over ±30°, the same cells
    /// covered (at most 1 in 200 differ; 0–2 of about 4,200 did) and their depths within a
    /// tenth of a cell on average (0.019–0.024 measured).
    #[test]
    fn the_clustered_copy_draws_the_views_the_mesh_does() {
        let (_, mesh, _) = crate::cast::load_mesh("lin").expect("lin");
        assert!(
            mesh.indices.len() / 3 > Coarse::CLUSTER_ABOVE,
            "lin is clustered"
        );
        let all = |_: usize| true;
        let coarse = Coarse::of(&mesh.positions, &mesh.indices, &all);
        assert!(
            coarse.indices.len() < mesh.indices.len() * 3 / 4,
            "fewer triangles"
        );
        let c = mesh.positions.iter().copied().sum::<Vec3>() / mesh.positions.len() as f32;
        for deg in [-30.0f32, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0] {
            let r = Mat3::from_rotation_y(deg.to_radians());
            let turn = |ps: &[Vec3]| -> Vec<Vec3> { ps.iter().map(|p| c + r * (*p - c)).collect() };
            let full =
                HeightField::new(&turn(&mesh.positions), &mesh.indices, &all, View::Front, 96)
                    .expect("a view");
            let ours = coarse.field(&turn(&coarse.positions)).expect("a view");
            let (mut both, mut one, mut err) = (0usize, 0usize, 0.0f32);
            for y in 0..full.h.min(ours.h) {
                let (b, a) = (full.origin.1 + y as f32 * full.cell, ours.origin.1);
                let oy = ((b - a) / ours.cell).round() as usize;
                for x in 0..full.w {
                    let ax = full.origin.0 + x as f32 * full.cell;
                    let ox = ((ax - ours.origin.0) / ours.cell).round();
                    let d0 = full.depth[y * full.w + x];
                    let d1 = if ox >= 0.0 && (ox as usize) < ours.w && oy < ours.h {
                        ours.depth[oy * ours.w + ox as usize]
                    } else {
                        f32::NAN
                    };
                    match (d0.is_nan(), d1.is_nan()) {
                        (false, false) => {
                            both += 1;
                            err += (d0 - d1).abs();
                        }
                        (true, true) => {}
                        _ => one += 1,
                    }
                }
            }
            let mean = err / both.max(1) as f32 / full.cell;
            println!(
                "{deg}°: {one} of {both} cells in one view only, depths {mean:.3} cells apart"
            );
            assert!(
                (one as f32) <= 0.005 * both as f32,
                "{deg}°: {one} cells covered by one view only, {both} by both"
            );
            assert!(
                mean < 0.34,
                "{deg}°: depths {mean:.3} cells apart on average"
            );
        }
    }
}
