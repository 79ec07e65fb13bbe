//! Lip parameters ↔ muscle weights (paper Eq. 16, spec §8.6), and measuring lips on a mesh.

use crate::curve::smoothstep;
use crate::landmarks::Landmarks;
use crate::lips::{sample_ts, LipShape};
use crate::mesh::{LipTag, Mesh, Part};
use crate::muscles::{MuscleId, MuscleWeights};
use crate::viseme::LipTarget;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use MuscleId::*;

/// The mouth frame of §3.4: origin between the corners, x along the corner line, y up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MouthFrame {
    /// Midpoint of the mouth corners.
    pub origin: DVec3,
    /// Unit x (toward the subject's left corner).
    pub x: DVec3,
    /// Unit y (up).
    pub y: DVec3,
    /// Unit z (out of the face).
    pub z: DVec3,
    /// Neutral half-width w₀.
    pub w0: f64,
    /// Neutral lower-lip depth h₁₀.
    pub h1: f64,
    /// Neutral upper-lip height h₂₀.
    pub h2: f64,
    /// Neutral Cupid's-bow offset.
    pub x_off: f64,
    /// A point inside the head (between the ears), for orienting normals.
    pub head_centre: DVec3,
}

/// The buccal corridor's colour (linear RGB): the mouth's lining in shadow.
pub(crate) const CORRIDOR: glam::Vec3 = glam::Vec3::new(0.05, 0.006, 0.005);

impl MouthFrame {
    /// From the landmarks.
    pub fn from_landmarks(lm: &Landmarks) -> Self {
        let cl = lm.get("mouth_corner_l");
        let cr = lm.get("mouth_corner_r");
        let origin = (cl + cr) * 0.5;
        let x = (cl - cr).normalize();
        let z = (DVec3::Z - x * x.z).normalize();
        let y = z.cross(x);
        let w0 = 0.5 * (cl - cr).length();
        let f = |p: DVec3| ((p - origin).dot(x), (p - origin).dot(y));
        let (pl, pr) = (f(lm.get("cupid_peak_l")), f(lm.get("cupid_peak_r")));
        let h2 = (0.5 * (pl.1 + pr.1)).max(0.05 * w0);
        let x_off = (0.5 * (pl.0.abs() + pr.0.abs())).clamp(0.02 * w0, 0.44 * w0);
        let h1 = (-f(lm.get("lower_lip_bottom")).1).max(0.05 * w0);
        let head_centre = (lm.get("ear_l") + lm.get("ear_r")) * 0.5;
        Self {
            origin,
            x,
            y,
            z,
            w0,
            h1,
            h2,
            x_off,
            head_centre,
        }
    }

    /// Model-space point of frame coordinates (x, y) on the frame plane.
    pub fn to_model(&self, x: f64, y: f64) -> DVec3 {
        self.origin + self.x * x + self.y * y
    }

    /// Frame coordinates of a model point.
    pub fn to_frame(&self, p: DVec3) -> (f64, f64, f64) {
        let d = p - self.origin;
        (d.dot(self.x), d.dot(self.y), d.dot(self.z))
    }

    /// Darken the inside of the mouth by how deep it sits behind the lips: the studio's light
    /// does not reach down a mouth, and a lit tongue read as a red ball held between the lips
    /// (issue 12's "aa"). Teeth, tongue and the mouth's lining take
    /// 1 − 0.75·smoothstep(0.3·w₀, 1.2·w₀, d), d the depth behind the corners; the tongue a
    /// further 0.6, the teeth past the lateral incisors down to none of their own colour and
    /// tinted with the corridor's lining; gloss falls with the square of the shade; the front
    /// teeth keep their colour.
    pub fn shade_cavity(&self, mesh: &mut Mesh) {
        let w0 = self.w0.max(1e-9);
        for (i, p) in mesh.positions.iter().enumerate() {
            let (x, y, z) = self.to_frame(p.as_dvec3());
            let (d, x) = (-z / w0, x.abs() / w0);
            let under = match mesh.parts[i] {
                // The tongue also lies under the palate: only its tip sees the light.
                Part::Tongue => 0.6,
                // Teeth toward the corners stand in the cheeks' shadow (the buccal corridor).
                // The jaw turns about the ear, so the side teeth drop least and stand between
                // the open lips at the corners; lit, they showed as fangs (Rosa), and at ×0.3
                // from 0.9 w₀ they were still light grey walls. Past the lateral incisors
                // (0.42 w₀) they are dark; the canines' edges, lit, still stood up as strips.
                // Past 0.42 w₀ they keep none of their own colour: at 3 % they were brown-grey
                // wedges between the open lips' corners (Rosa, Amara, "aa").
                Part::TeethUpper | Part::TeethLower => 1.0 - smoothstep(0.22, 0.42, x),
                Part::Mouth => 1.0,
                // The lining of a mouth modelled as skin (the MakeHuman cast, scans): well
                // behind the lips, between the corners, from under the tongue to the palate.
                Part::Skin if d > 0.5 && x < 0.9 && (-w0..1.5 * w0).contains(&y) => 1.0,
                _ => continue,
            };
            let shade = ((1.0 - 0.75 * smoothstep(0.3, 1.2, d)) * under) as f32;
            mesh.colors[i] *= shade;
            if matches!(mesh.parts[i], Part::TeethUpper | Part::TeethLower) {
                // What light reaches the side teeth comes off the cheeks' red lining: grey,
                // they read as dark teal bars under the cool fill light.
                mesh.colors[i] += (1.0 - under) as f32 * CORRIDOR;
            }
            // The shadow takes the highlight too: darkened teeth that kept their gloss still
            // shone white at an open mouth's corners (Rosa's "fangs", issue 12).
            if let Some(g) = mesh.gloss.get_mut(i) {
                *g *= shade * shade;
            }
        }
    }

    /// The neutral lip shape the landmarks imply (δ unknown → 0.3).
    pub fn rest_shape(&self) -> LipShape {
        LipShape {
            w: self.w0,
            h1: self.h1,
            h2: self.h2,
            x_off: self.x_off,
            delta: 0.3,
            s: 0.0,
        }
    }
}

/// Gains S of §8.6, one per routed weight group, found by calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LipGains {
    /// Widening: ZM.ω₀ = AD.ω₀.
    pub w: f64,
    /// Narrowing: OO.ω₀(=ω₄) and OO.ω₂.
    pub w_narrow: f64,
    /// Upper lip: LL.ω₀.
    pub h2: f64,
    /// Mouth opening: jaw.
    pub h1_jaw: f64,
    /// Mouth opening: OO.ω₂, on a head whose jaw cannot open its mouth (see `ring_share`).
    pub h1_ring: f64,
    /// The share of an opening the ring takes: 0 where the jaw opens the mouth, 0.4 on a
    /// sealed scan (no inside; its jaw only stretches the lips' seam, a quarter as far).
    pub ring_share: f64,
    /// Lower lip raised: Mentalis.ω₄.
    pub h1_mentalis: f64,
    /// Cupid's bow: OO.ω₁ = ω₃.
    pub x: f64,
    /// Lower-lip flatness: Mentalis.ω₁..₃.
    pub delta: f64,
    /// Rows whose calibration failed and use defaults instead.
    pub uncalibrated: Vec<String>,
}

impl LipGains {
    /// The rows speech rests on: each must calibrate on a head (the Cupid's bow and δ are
    /// weakly identifiable on our meshes and may keep their defaults).
    pub const SPEECH_ROWS: [&'static str; 5] = ["w", "w_narrow", "h2", "h1_jaw", "h1_mentalis"];
}

impl Default for LipGains {
    fn default() -> Self {
        Self {
            w: 4.0,
            w_narrow: 4.0,
            h2: 3.0,
            h1_jaw: 1.5,
            h1_ring: 4.0,
            ring_share: 0.0,
            h1_mentalis: 4.0,
            x: 3.0,
            delta: 1.0,
            uncalibrated: Vec::new(),
        }
    }
}

/// Δp̂ = (Δŵ, Δĥ₁, Δĥ₂, Δx̂, Δδ) normalised against neutral (§8.6).
pub type LipDelta = [f64; 5];

/// Δp̂ between two measured shapes.
pub fn lip_delta(now: &LipShape, rest: &LipShape) -> LipDelta {
    let w0 = rest.w;
    [
        (now.w - w0) / w0,
        (now.h1 - rest.h1) / w0,
        (now.h2 - rest.h2) / w0,
        (now.x_off - rest.x_off) / w0,
        now.delta - rest.delta,
    ]
}

/// Δp̂ for a normalised viseme target p̂ (§9.2) on this mouth.
pub fn target_delta(t: &LipTarget, mouth: &MouthFrame) -> LipDelta {
    let w0 = mouth.w0;
    let p = t.0;
    [
        p[0] - 1.0,
        (p[1] - 1.0) * mouth.h1 / w0,
        (p[2] - 1.0) * mouth.h2 / w0,
        (p[3] - 1.0) * mouth.x_off / w0,
        p[4],
    ]
}

/// The orbicularis oris increments of a narrowing, per unit: §8.6's ω₂, ω₀ = ω₄ at half of
/// it, and ω₁ = ω₃ lowered as much as ω₂ rises. The spec's row alone (ω₀ = ω₄ = ω₂) drew the
/// lips to a diamond and gathered the upper lip into a peak under P₀; ω₁ = ω₃ alone narrowed
/// no further than 0.92 of the width (their weights reach ω_min). Together: "ou" at 0.63–0.79
/// of the rest width on the human cast (Lin the 0.63), where the ring inside the head left
/// Kwame at 0.94.
pub const NARROW: [f64; 5] = [0.25, -0.5, 0.5, -0.5, 0.25];

/// Eq. 16 with the routing table of §8.6, and three departures from it. Returns increments
/// and the jaw value.
///
/// The ring of §3.4 pulls its knots toward one control point at a time, so its rows shape
/// the mouth by points: an opening by OO.ω₂ drops the lower lip in a V under its middle, an
/// upper lip raised by OO.ω₁ = ω₃ (toward points 8w0/3 out, with P₀ fixed) bends into a V
/// over it, and a narrowing by OO.ω₀ = ω₄ and ω₂ alone draws the lips to a diamond. So:
/// * the opening h₁ is the jaw's alone (the jaw is what opens a mouth in speech), except on a
///   sealed scan, whose jaw opens it a quarter as far: there the ring takes 0.4 of it, V and all;
/// * h₂ is the levator labii's alone (OO.ω₁ = ω₃ at +0.5 moved h₂ by less than 1e-3 on every
///   head we have: its gain was never more than a default);
/// * a narrowing also lowers OO.ω₁ = ω₃, which pushes the ring off the lateral points toward
///   the midline along its whole length (see `NARROW` and the calibration in `lipgain`).
pub fn lip_weights(d: &LipDelta, g: &LipGains) -> (MuscleWeights, f64) {
    let mut w = MuscleWeights::ZERO;
    let mut jaw = 0.0;
    let [dw, dh1, dh2, dx, dd] = *d;
    if dw > 0.0 {
        for m in [
            ZygomaticMajorL,
            ZygomaticMajorR,
            AngularDepressorL,
            AngularDepressorR,
        ] {
            w.get_mut(m)[0] += g.w * dw;
        }
    } else if dw < 0.0 {
        let oo = w.get_mut(OrbicularisOris);
        for (o, n) in oo.iter_mut().zip(NARROW) {
            *o += n * g.w_narrow * -dw;
        }
    }
    for m in [LevatorLabiiL, LevatorLabiiR] {
        w.get_mut(m)[0] += g.h2 * dh2;
    }
    {
        let oo = w.get_mut(OrbicularisOris);
        oo[1] += g.x * dx;
        oo[3] += g.x * dx;
    }
    if dh1 > 0.0 {
        w.get_mut(OrbicularisOris)[2] += g.ring_share * g.h1_ring * dh1;
        jaw = (1.0 - g.ring_share) * g.h1_jaw * dh1;
    } else if dh1 < 0.0 {
        w.get_mut(Mentalis)[4] += g.h1_mentalis * -dh1;
    }
    for v in &mut w.get_mut(Mentalis)[1..=3] {
        *v += g.delta * dd;
    }
    (w, jaw)
}

/// Loop vertices: (abscissa fraction, vertex) for the upper then the lower contour.
pub type LipLoop = (Vec<(f64, u32)>, Vec<(f64, u32)>);

/// Sample fractions along the lip contours.
const LOOP_SAMPLES: usize = 17;

/// The outer-lip vertex loop: for each sample fraction, the nearest front skin vertex.
pub fn lip_loop(mesh: &Mesh, mouth: &MouthFrame, tags: &[LipTag]) -> LipLoop {
    let rest = mouth.rest_shape();
    let fr = sample_ts(1.0, LOOP_SAMPLES);
    let pick = |upper: bool| -> Vec<(f64, u32)> {
        fr.iter()
            .filter_map(|&f| {
                let (x, y) = if upper {
                    rest.upper(f * rest.w)
                } else {
                    rest.lower(f * rest.w)
                };
                let want = if upper { LipTag::Upper } else { LipTag::Lower };
                mesh.positions
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| {
                        mesh.parts[*i] == Part::Skin && (tags[*i] == want || f.abs() > 0.95)
                    })
                    .map(|(i, p)| {
                        let (px, py, pz) = mouth.to_frame(p.as_dvec3());
                        (i, (px - x).powi(2) + (py - y).powi(2), pz)
                    })
                    .filter(|(_, _, pz)| *pz > -0.6 * mouth.w0)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(i, _, _)| (f, i as u32))
            })
            .collect()
    };
    (pick(true), pick(false))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// One vertex per case; the mouth corners' midpoint at the origin, the face looking down
    /// +z, w₀ = 2.
    fn shaded(part: Part, p: Vec3) -> f32 {
        shaded_with_gloss(part, p, 0.0).0
    }

    /// Colour and gloss after shading, for a white vertex of gloss `g`.
    fn shaded_with_gloss(part: Part, p: Vec3, g: f32) -> (f32, f32) {
        let frame = MouthFrame {
            origin: DVec3::ZERO,
            x: DVec3::X,
            y: DVec3::Y,
            z: DVec3::Z,
            w0: 2.0,
            h1: 0.5,
            h2: 0.5,
            x_off: 0.5,
            head_centre: DVec3::new(0.0, 0.0, -8.0),
        };
        let mut m = Mesh {
            positions: vec![p],
            normals: vec![Vec3::Z],
            colors: vec![Vec3::ONE],
            gloss: vec![g],
            parts: vec![part],
            ..Mesh::default()
        };
        frame.shade_cavity(&mut m);
        (m.colors[0].x, m.gloss[0])
    }

    #[test]
    fn teeth_in_the_cheeks_shadow_lose_their_highlight_too() {
        // A wet tooth keeps its gloss at the front...
        assert_eq!(
            shaded_with_gloss(Part::TeethLower, Vec3::new(0.0, -0.3, -0.4), 0.8),
            (1.0, 0.8)
        );
        // ...and at a corner, where it is dark, it no longer shines (a highlight on a dark
        // tooth still drew it as a pale wedge).
        let (c, g) = shaded_with_gloss(Part::TeethLower, Vec3::new(1.2, -0.3, -0.4), 0.8);
        assert!(c < 0.1 && g < 0.01, "colour {c}, gloss {g}");
    }

    #[test]
    fn the_inside_of_the_mouth_darkens_with_depth_and_toward_the_corners() {
        // The front teeth, just behind the corners' plane, keep their colour.
        assert_eq!(shaded(Part::TeethUpper, Vec3::new(0.0, 0.3, -0.4)), 1.0);
        // Deep in the mouth: down to a quarter.
        let deep = shaded(Part::TeethLower, Vec3::new(0.0, -0.3, -3.0));
        assert!((deep - 0.25).abs() < 1e-6, "{deep}");
        // Teeth at the corners stand in the cheeks' shadow even at the front: they take the
        // corridor's red lining's colour, none of their own.
        let side = shaded(Part::TeethUpper, Vec3::new(1.9, 0.3, -0.4));
        assert!((side - CORRIDOR.x).abs() < 1e-6, "{side}");
        // The tongue lies under the palate: its tip, at the front, already at 0.6.
        assert!((shaded(Part::Tongue, Vec3::new(0.0, 0.0, -0.5)) - 0.6).abs() < 1e-6);
        // The mouth's lining when it is skin: deep and between the corners only.
        assert!(shaded(Part::Skin, Vec3::new(0.0, 0.5, -2.4)) < 0.5);
        // The face itself is never touched: lips in front, cheeks beside, the chin below.
        for p in [
            Vec3::new(0.0, 0.5, 0.6),
            Vec3::new(2.5, 0.0, -1.5),
            Vec3::new(0.0, -2.5, -1.5),
        ] {
            assert_eq!(shaded(Part::Skin, p), 1.0, "{p}");
        }
        // Nor are the eyes.
        assert_eq!(shaded(Part::EyeL, Vec3::new(0.0, 0.0, -3.0)), 1.0);
    }
}
