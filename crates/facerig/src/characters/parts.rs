//! Separate parts of a head: ellipsoids, eyeballs, lids, teeth, ears.

use super::*;

/// A UV sphere-like ellipsoid; `inward` flips the winding (for the mouth cavity).
#[allow(clippy::too_many_arguments)]
pub(crate) fn ellipsoid(
    centre: Vec3,
    radii: Vec3,
    rings: usize,
    segs: usize,
    color: Vec3,
    gloss: f32,
    part: Part,
    inward: bool,
) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..=rings {
        let th = PI * i as f32 / rings as f32;
        for j in 0..segs {
            let ph = 2.0 * PI * j as f32 / segs as f32;
            let d = Vec3::new(th.sin() * ph.sin(), th.cos(), th.sin() * ph.cos());
            m.positions.push(centre + d * radii);
            m.colors.push(color);
            m.gloss.push(gloss);
            m.parts.push(part);
        }
    }
    for i in 0..rings {
        for j in 0..segs {
            let j2 = (j + 1) % segs;
            let a = (i * segs + j) as u32;
            let b = (i * segs + j2) as u32;
            let c = ((i + 1) * segs + j) as u32;
            let d = ((i + 1) * segs + j2) as u32;
            if inward {
                m.indices.extend_from_slice(&[a, b, c, b, d, c]);
            } else {
                m.indices.extend_from_slice(&[a, c, b, b, c, d]);
            }
        }
    }
    m.normals = vec![Vec3::Z; m.positions.len()];
    m
}

/// Eyeball as rings around the gaze axis (+z) so the iris and pupil edges are crisp.
pub(super) fn eyeball(centre: Vec3, r: f32, iris: Vec3, part: Part) -> Mesh {
    let pupil_a = 0.2;
    let iris_a = 0.47;
    let angles: Vec<f32> = {
        let mut a = vec![
            0.0,
            0.1,
            pupil_a,
            pupil_a + 0.001,
            0.3,
            0.4,
            iris_a,
            iris_a + 0.001,
        ];
        for k in 1..=12 {
            a.push(iris_a + (PI - iris_a) * k as f32 / 12.0);
        }
        a
    };
    let segs = 28;
    let sclera = srgb_to_linear([0.93, 0.91, 0.88]);
    let pupil = Vec3::splat(0.01);
    let mut m = Mesh::default();
    for (i, &a) in angles.iter().enumerate() {
        for j in 0..segs {
            let ph = 2.0 * PI * j as f32 / segs as f32;
            let d = Vec3::new(a.sin() * ph.cos(), a.sin() * ph.sin(), a.cos());
            // Cornea bulge over the iris.
            let bulge = if a <= iris_a {
                1.0 + 0.06 * (1.0 - a / iris_a)
            } else {
                1.0
            };
            m.positions.push(centre + d * (r * bulge));
            let col = if i <= 2 {
                pupil
            } else if i <= 6 {
                let k = (a - pupil_a) / (iris_a - pupil_a);
                iris * (0.7 + 0.6 * k) * (0.9 + 0.1 * (ph * 9.0).sin())
            } else {
                sclera * (1.0 - 0.12 * smooth(1.2, 2.4, a))
            };
            m.colors.push(col);
            m.gloss.push(1.0);
            m.parts.push(part);
        }
    }
    for i in 0..angles.len() - 1 {
        for j in 0..segs {
            let j2 = (j + 1) % segs;
            let a = (i * segs + j) as u32;
            let b = (i * segs + j2) as u32;
            let c = ((i + 1) * segs + j) as u32;
            let d = ((i + 1) * segs + j2) as u32;
            m.indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    m.normals = vec![Vec3::Z; m.positions.len()];
    m
}

/// A spherical lid cap between elevations `e0` < `e1` (radians), front azimuths ±`az`.
/// The lid caps are sized so that [`crate::rig::LID_CLOSE_DEG`] closes the eye.
pub(super) fn lid(
    centre: Vec3,
    r: f32,
    e0: f32,
    e1: f32,
    az: f32,
    color: Vec3,
    part: Part,
) -> Mesh {
    let (ne, na) = (8, 18);
    let mut m = Mesh::default();
    for i in 0..=ne {
        let e = e0 + (e1 - e0) * i as f32 / ne as f32;
        for j in 0..=na {
            let a = -az + 2.0 * az * j as f32 / na as f32;
            let d = Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos());
            m.positions.push(centre + d * r);
            // Lash line: darker at the free edge.
            let edge = if part == Part::LidUpperL || part == Part::LidUpperR {
                i == 0
            } else {
                i == ne
            };
            m.colors.push(if edge { color * 0.25 } else { color });
            m.gloss.push(0.1);
            m.parts.push(part);
        }
    }
    let w = na + 1;
    for i in 0..ne {
        for j in 0..na {
            let a = (i * w + j) as u32;
            let b = (i * w + j + 1) as u32;
            let c = ((i + 1) * w + j) as u32;
            let d = ((i + 1) * w + j + 1) as u32;
            m.indices.extend_from_slice(&[a, b, c, b, d, c]);
        }
    }
    m.normals = vec![Vec3::Z; m.positions.len()];
    m
}

/// The mouth's cavity (seen from within) round `centre`, in the generated heads' units.
pub(crate) const CAVITY_RADII: Vec3 = Vec3::new(2.5, 1.9, 2.4);

/// The mouth's cavity: an ellipsoid of [`CAVITY_RADII`] seen from within.
pub(crate) fn mouth_cavity(centre: Vec3, color: Vec3) -> Mesh {
    ellipsoid(centre, CAVITY_RADII, 14, 24, color, 0.05, Part::Mouth, true)
}

/// A pocket behind a mouth corner (centred at `centre`), in the buccal corridor's dark
/// lining: the cavity narrows toward its sides, and a spread corner showed the backdrop.
pub(crate) fn corner_pocket(centre: Vec3) -> Mesh {
    ellipsoid(
        centre,
        Vec3::new(0.75, 0.95, 0.85),
        8,
        12,
        crate::lipmap::CORRIDOR,
        0.0,
        Part::Mouth,
        true,
    )
}

/// The upper and lower rows of teeth, the arch's centre at `centre` (the upper row's front
/// 2 in front of it), the slit at height `slit_y`: generated heads' units.
pub(crate) fn teeth_rows(centre: Vec3, slit_y: f32) -> Mesh {
    let mut m = teeth(centre, 2.0, slit_y + 0.35, slit_y - 0.32, Part::TeethUpper);
    m.append(&teeth(
        centre + Vec3::new(0.0, 0.0, -0.12),
        1.85,
        slit_y - 0.4,
        slit_y - 1.0,
        Part::TeethLower,
    ));
    m
}

/// A curved row of teeth: front, biting edge, back and gum-side surfaces on an arc.
///
/// Each face has its own vertices, so the corners stay sharp: with the four corners shared,
/// the normals rounded the band into a tube and its colour ran from the gum's to white over the
/// whole front, and the teeth read as a chrome band (dark, a bright stripe along the middle;
/// issue 12). The front bulges a little (a tooth's labial face is convex) and the gum is a
/// strip along its root edge.
fn teeth(centre: Vec3, radius: f32, y_top: f32, y_bot: f32, part: Part) -> Mesh {
    let white = srgb_to_linear([0.95, 0.93, 0.86]);
    let gum = srgb_to_linear([0.75, 0.35, 0.38]);
    let n = 40;
    let th = 0.35;
    let upper = part == Part::TeethUpper;
    // The front's rows from top to bottom as (fraction down, outward bulge); the gum is the
    // strip at the root, the top of the upper row and the foot of the lower.
    let rows: [(f32, f32); 6] = [
        (0.0, 0.0),
        (0.22, 0.02),
        (0.27, 0.03),
        (0.55, 0.045),
        (0.85, 0.03),
        (1.0, 0.0),
    ];
    let root = |f: f32| if upper { f < 0.25 } else { f > 0.75 };
    let (root_y, edge_y) = if upper {
        (y_top, y_bot)
    } else {
        (y_bot, y_top)
    };
    let y_at = |f: f32| y_top + (y_bot - y_top) * f;
    // Faces as rows of (radial offset, y, gum?), walked round the band's section in one
    // sense (front downward, under, back upward, over) so that every face winds alike.
    let faces: [Vec<(f32, f32, bool)>; 4] = [
        if upper {
            rows.iter().map(|&(f, b)| (b, y_at(f), root(f))).collect()
        } else {
            rows.iter()
                .rev()
                .map(|&(f, b)| (b, y_at(1.0 - f), root(1.0 - f)))
                .collect()
        },
        vec![(0.0, y_bot, !upper), (-th, y_bot, !upper)],
        vec![(-th, y_bot, !upper), (-th, y_top, upper)],
        vec![(-th, y_top, upper), (0.0, y_top, upper)],
    ];
    let mut m = Mesh::default();
    for face in &faces {
        let first = m.positions.len() as u32;
        let rows = face.len() as u32;
        for k in 0..=n {
            let psi = -1.25 + 2.5 * k as f32 / n as f32;
            let gap = ((psi * 7.0).sin().abs()).powf(0.3);
            let depth_fall = 0.6 * psi * psi;
            for &(dr, y, is_gum) in face {
                // The bulge (dr > 0) fades into the gaps between the teeth; the back stays put.
                let rr = radius + if dr > 0.0 { dr * gap } else { dr } + 0.04 * gap;
                // Each tooth's biting corners are rounded: at a gap the edge draws back toward
                // the root, so the row's edge is scalloped tooth by tooth.
                let e = (y - root_y) / (edge_y - root_y);
                let y = y + (root_y - edge_y) * 0.2 * e * e * (1.0 - gap);
                m.positions.push(Vec3::new(
                    centre.x + rr * psi.sin(),
                    y,
                    centre.z + rr * psi.cos() - depth_fall,
                ));
                m.colors.push(if is_gum {
                    gum
                } else {
                    white * (0.75 + 0.25 * gap)
                });
                m.gloss.push(0.5);
                m.parts.push(part);
            }
        }
        for k in 0..n as u32 {
            for r in 0..rows - 1 {
                let a = first + k * rows + r;
                let (b, c, d) = (a + 1, a + rows, a + rows + 1);
                m.indices.extend_from_slice(&[a, b, c, b, d, c]);
            }
        }
    }
    m.normals = vec![Vec3::Z; m.positions.len()];
    m
}

pub(super) fn ear(centre: Vec3, side: f32, skin: Vec3) -> Mesh {
    let mut e = ellipsoid(
        centre,
        Vec3::new(0.55, 2.9, 1.7),
        16,
        20,
        skin * Vec3::new(1.0, 0.9, 0.9),
        0.08,
        Part::Accessory,
        false,
    );
    for (p, c) in e.positions.iter_mut().zip(e.colors.iter_mut()) {
        let d = *p - centre;
        // Tilt back, flare outward at the rim, hollow the concha.
        let rim = ((d.y / 2.9).powi(2) + (d.z / 1.7).powi(2)).sqrt();
        if d.x * side > 0.0 {
            let hollow = (1.0 - rim).max(0.0);
            p.x -= side * 0.5 * hollow;
            *c *= 1.0 - 0.45 * hollow;
        }
        p.x += side * 0.35 * rim * rim;
        p.z -= 0.25 * d.y;
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The teeth read as teeth, not a chrome band: the front faces outward over its height
    /// (its corners are not rounded into a tube) and is white but for the gum at its root.
    #[test]
    fn a_row_of_teeth_has_a_flat_white_front_and_the_gum_at_its_root() {
        for part in [Part::TeethUpper, Part::TeethLower] {
            let (y_top, y_bot) = (0.35, -0.32);
            let mut m = teeth(Vec3::ZERO, 2.0, y_top, y_bot, part);
            m.recompute_normals();
            let gum = srgb_to_linear([0.75, 0.35, 0.38]);
            let mut front = 0;
            // The front face is built first: 41 points along the arc, 6 rows each.
            for (i, p) in m.positions.iter().enumerate().take(41 * 6) {
                if p.x.abs() > 0.8 {
                    continue;
                }
                front += 1;
                let out = Vec3::new(p.x, 0.0, p.z).normalize();
                assert!(
                    m.normals[i].dot(out) > 0.9,
                    "{part:?}: front normal {:?} at {p:?}",
                    m.normals[i]
                );
                let f = (y_top - p.y) / (y_top - y_bot);
                let at_root = if part == Part::TeethUpper {
                    f < 0.25
                } else {
                    f > 0.75
                };
                assert_eq!(
                    m.colors[i] == gum,
                    at_root,
                    "{part:?}: colour at {f:.2} down"
                );
            }
            assert!(front > 40, "{part:?}: {front} front vertices");
        }
    }
}
