//! Markerless lips over a clip (paper §8, spec §8): the face found every few frames, the
//! mouth tracked in between by warm-starting the lip map and the fit from the last frame.

use crate::colour::Lab;
use crate::face::{FaceBox, FaceFinder};
use crate::lipfit::{fit, read_mouth, MouthReading};
use crate::lipmap::{lip_map, Centres, Grid, LipMap};
use crate::video::Frame;
use crate::VisionError;
use facerig::lips::{LipParams, LipShape};

/// The mouth centre below the face box centre, in box widths (SeetaFace boxes run from the
/// brows to the chin).
const MOUTH_BELOW: f64 = 0.30;

/// Frames between face detections.
pub const DETECT_EVERY: usize = 5;

/// One frame's raw result, before bridging and normalisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Displayed frame number.
    pub index: usize,
    /// Seconds.
    pub t: f64,
    /// The face box, on frames where the detector ran and found one.
    pub face: Option<FaceBox>,
    /// The mouth, when a fit was made.
    pub mouth: Option<MouthReading>,
    /// Grid the map was made on (for drawing).
    pub grid: Option<Grid>,
    /// 0–1: how sure the fit is.
    pub confidence: f64,
}

/// The tracker's state between frames.
pub struct LipTracker {
    finder: FaceFinder,
    lab: Lab,
    face: Option<FaceBox>,
    last: Option<(LipParams, Centres)>,
    /// Mouth centre relative to the face box centre, in face widths (learned once).
    offset: Option<(f64, f64)>,
    since_detect: usize,
    /// The last map, kept for drawing the overlay.
    pub map: Option<LipMap>,
}

impl LipTracker {
    /// A tracker with the compiled-in face model.
    pub fn new() -> Result<Self, VisionError> {
        Ok(LipTracker {
            finder: FaceFinder::new()?,
            lab: Lab::new(),
            face: None,
            last: None,
            offset: None,
            since_detect: 0,
            map: None,
        })
    }

    fn find_face(&mut self, f: &Frame) -> Option<FaceBox> {
        let found = match self.face {
            // Near the last face, at a scale that makes it about 50 detector pixels wide.
            // The detector's pyramid always starts at full scale (rustface ignores the
            // minimum face size), so the picture is shrunk instead: at 80 pixels it was a
            // quarter of the analysis. Coarser boxes cost nothing since the readings stopped
            // depending on the box (the face size is averaged over a second).
            Some(b) => {
                let shrink = ((b.w / 50.0).round() as usize).max(1);
                let m = b.w * 0.6;
                let x = (b.x - m).max(0.0) as usize;
                let y = (b.y - m).max(0.0) as usize;
                let r = (x, y, (b.w + 2.0 * m) as usize, (b.h + 2.0 * m) as usize);
                // Windows 8 pixels apart, not 4: the cascade's later stages cost in
                // proportion to the windows its first stage passes (a sixth of the analysis
                // at 4), and its box regression still places the box (d11 opening r 0.910 →
                // 0.918, d20 0.909 → 0.928; width 0.862 → 0.861, 0.884 → 0.878).
                self.finder
                    .detect_in(f, r, shrink, 40, 8)
                    .or_else(|| self.finder.detect(f))
            }
            None => self.finder.detect(f),
        };
        if let Some(d) = found {
            self.face = Some(d);
        }
        found
    }

    /// Where the mouth should be for this face box.
    fn expected_mouth(&self, b: &FaceBox) -> (f64, f64) {
        let (cx, cy) = b.centre();
        let (ox, oy) = self.offset.unwrap_or((0.0, MOUTH_BELOW));
        (cx + ox * b.w, cy + oy * b.w)
    }

    /// Whether a fit is a plausible mouth for this face.
    fn plausible(&self, r: &MouthReading) -> bool {
        let Some(b) = self.face else {
            return true;
        };
        let p = &r.params;
        let (ex, ey) = self.expected_mouth(&b);
        let near = (p.xc - ex).abs() < 0.15 * b.w && (p.yc - ey).abs() < 0.15 * b.w;
        let sized = (0.08 * b.w..0.31 * b.w).contains(&p.shape.w);
        near && sized && r.contrast > 0.08
    }

    /// A first guess of the mouth inside a map: the lip cells' extent, then the spec's §8.5
    /// initial shape.
    fn initial(map: &LipMap, fw: f64) -> Option<LipParams> {
        let grid = map.grid;
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for j in 0..grid.h {
            for i in 0..grid.w {
                if map.m[j * grid.w + i] > 0.5 {
                    xs.push(i as f64);
                    ys.push(j as f64);
                }
            }
        }
        if xs.len() < 12 {
            return None;
        }
        // Quantiles by selection (the sorted array's values, without the sort).
        let q = |v: &mut [f64], p: f64| {
            let k = ((v.len() - 1) as f64 * p) as usize;
            *v.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let (x0, x1) = (q(&mut xs, 0.05), q(&mut xs, 0.95));
        let (cx, cy) = grid.to_image((0.5 * (x0 + x1), q(&mut ys, 0.5)));
        let w = (0.5 * (x1 - x0) * grid.step).clamp(0.1 * fw, 0.25 * fw);
        Some(LipParams {
            xc: cx,
            yc: cy,
            phi: 0.0,
            shape: LipShape::first_guess(w),
        })
    }

    /// Analyse one frame.
    pub fn push(&mut self, f: &Frame) -> Observation {
        let mut face = None;
        if self.face.is_none() || self.since_detect >= DETECT_EVERY {
            face = self.find_face(f);
            self.since_detect = 0;
        }
        self.since_detect += 1;
        let mut obs = Observation {
            index: f.index,
            t: f.t,
            face,
            mouth: None,
            grid: None,
            confidence: 0.0,
        };
        let Some(b) = self.face else {
            return obs;
        };
        let fw = b.w;
        // The region is anchored to the face: at the last mouth while it stays where the face
        // says a mouth is, at the face's mouth otherwise. It cannot drift onto clothing.
        let expected = self.expected_mouth(&b);
        let anchor = match self.last {
            Some((p, _)) if (p.xc - expected.0).hypot(p.yc - expected.1) < 0.12 * fw => {
                (p.xc, p.yc)
            }
            _ => expected,
        };
        // 96 cells across the region (1.7 px for a 270-px face): at 64 the closed mouth's
        // dark line and the thin openings fell between cells (d11 opening r 0.89 against
        // 0.91), at 48 they were lost (0.64).
        let step = (0.6 * fw / 96.0).max(1.0);
        let grid = Grid::cover(
            anchor.0 - 0.30 * fw,
            anchor.1 - 0.20 * fw,
            anchor.0 + 0.30 * fw,
            anchor.1 + 0.24 * fw,
            step,
        );
        let warm = if face.is_some() {
            None
        } else {
            self.last.map(|l| l.1)
        };
        let prior = Some((anchor, (0.22 * fw, 0.13 * fw)));
        let map = lip_map(f, grid, &self.lab, warm, prior);
        let max_w = 0.3 * fw;
        // Two starts, the better J kept: the last frame's mouth (warm, spec §8.5) and a fresh
        // guess from this map's lip cells (so a bad frame is not inherited). Running the
        // fresh one on every other frame only is 10-25 % faster but cost d20's width r 0.1.
        let fresh = Self::initial(&map, fw);
        let fitted = match (self.last, fresh) {
            (Some((prev, _)), Some(init)) => {
                let a = fit(&map, &prev, false, max_w);
                let b = fit(&map, &init, false, max_w);
                Some(if a.1 >= b.1 { a.0 } else { b.0 })
            }
            (Some((prev, _)), None) => Some(fit(&map, &prev, false, max_w).0),
            (None, Some(init)) => Some(fit(&map, &init, true, max_w).0),
            (None, None) => None,
        };
        obs.grid = Some(grid);
        let Some(p) = fitted else {
            self.map = Some(map);
            return obs;
        };
        let reading = read_mouth(&map, &p);
        obs.mouth = Some(reading);
        if self.plausible(&reading) {
            obs.confidence = ((reading.contrast - 0.08) / 0.35).clamp(0.0, 1.0);
            self.last = Some((p, map.centres));
            let (cx, cy) = b.centre();
            let now = ((p.xc - cx) / fw, (p.yc - cy) / fw);
            // Learned slowly and kept near where mouths are in SeetaFace boxes, so a run of
            // bad fits cannot walk the region off the face (it did, onto a pink shirt).
            let o = match self.offset {
                Some(o) => (0.8 * o.0 + 0.2 * now.0, 0.8 * o.1 + 0.2 * now.1),
                None => now,
            };
            self.offset = Some((
                o.0.clamp(-0.06, 0.06),
                o.1.clamp(MOUTH_BELOW - 0.08, MOUTH_BELOW + 0.08),
            ));
        } else {
            self.last = None;
        }
        self.map = Some(map);
        obs
    }
}
