//! The front and side views an admin places landmarks on: orthographic height fields of the
//! face (so a click maps to exactly one surface point), shaded, with the landmarks as dots
//! coloured by confidence (green sure, amber unsure, red a guess to check; blue placed by hand).

use super::height::{HeightField, View};
use facerig::{Mesh, Part};
use glam::Vec3;
use raster::Frame;

/// Cells of the height field from the head's bottom to its top.
const CELLS_TALL: usize = 240;
/// Picture pixels a cell.
pub const SCALE: usize = 2;

/// The two views of a head.
pub struct Views {
    /// From the front.
    pub front: HeightField,
    /// From the subject's left.
    pub side: HeightField,
}

/// A landmark as drawn.
#[derive(Debug, Clone)]
pub struct Dot {
    /// Its name.
    pub name: String,
    /// Where.
    pub point: Vec3,
    /// 0..1.
    pub confidence: f32,
    /// Placed by an admin.
    pub placed: bool,
}

/// Which view, by its URL name.
pub fn view_named(s: &str) -> Option<View> {
    match s {
        "front" => Some(View::Front),
        "side" => Some(View::Left),
        _ => None,
    }
}

impl Views {
    /// The views of a head (skin and eyes only: hair and clothes hide landmarks).
    pub fn new(mesh: &Mesh) -> Option<Self> {
        let keep = |i: usize| matches!(mesh.parts[i], Part::Skin | Part::EyeL | Part::EyeR);
        Some(Self {
            front: HeightField::new(
                &mesh.positions,
                &mesh.indices,
                &keep,
                View::Front,
                CELLS_TALL,
            )?,
            side: HeightField::new(
                &mesh.positions,
                &mesh.indices,
                &keep,
                View::Left,
                CELLS_TALL,
            )?,
        })
    }

    fn field(&self, v: View) -> &HeightField {
        match v {
            View::Front => &self.front,
            _ => &self.side,
        }
    }

    /// Picture size of a view.
    pub fn size(&self, v: View) -> (usize, usize) {
        let f = self.field(v);
        (f.w * SCALE, f.h * SCALE)
    }

    /// The surface point under a pixel of a view.
    pub fn pick(&self, v: View, px: f32, py: f32) -> Option<Vec3> {
        self.field(v).pick(px, py, SCALE)
    }

    /// Where a point is drawn on a view (pixels).
    pub fn pixel(&self, v: View, p: Vec3) -> (f32, f32) {
        self.field(v).pixel_of(p, SCALE)
    }

    /// A shaded view with the dots drawn on.
    pub fn picture(&self, v: View, dots: &[Dot]) -> Frame {
        let f = self.field(v);
        let (w, h, rgba) = f.picture(SCALE);
        let mut frame = Frame {
            width: w,
            height: h,
            rgba,
        };
        for d in dots {
            // The side view shows the subject's left; right-side points are behind it.
            if v != View::Front && d.name.ends_with("_r") {
                continue;
            }
            let (x, y) = self.pixel(v, d.point);
            let rgb = dot_colour(d);
            disc(&mut frame, x, y, 4.5, [20, 20, 20]);
            disc(&mut frame, x, y, 3.2, rgb);
        }
        frame
    }
}

/// Colour of a dot: blue placed by hand; green ≥ 0.7; amber ≥ 0.45; red below.
pub fn dot_colour(d: &Dot) -> [u8; 3] {
    if d.placed {
        [60, 140, 255]
    } else if d.confidence >= 0.7 {
        [60, 210, 90]
    } else if d.confidence >= 0.45 {
        [250, 190, 40]
    } else {
        [240, 60, 50]
    }
}

fn disc(f: &mut Frame, cx: f32, cy: f32, r: f32, rgb: [u8; 3]) {
    let (x0, x1) = (
        (cx - r).floor().max(0.0) as usize,
        ((cx + r).ceil() as usize).min(f.width.saturating_sub(1)),
    );
    let (y0, y1) = (
        (cy - r).floor().max(0.0) as usize,
        ((cy + r).ceil() as usize).min(f.height.saturating_sub(1)),
    );
    for y in y0..=y1 {
        for x in x0..=x1 {
            let d = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt();
            if d <= r {
                let o = (y * f.width + x) * 4;
                if o + 3 < f.rgba.len() {
                    f.rgba[o..o + 3].copy_from_slice(&rgb);
                }
            }
        }
    }
}
