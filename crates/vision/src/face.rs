//! Finding the face: the SeetaFace cascade (`rustface`, its model compiled in) on a
//! half-size luma image every few frames, smoothed between detections.

use crate::video::Frame;
use rustface::{Detector, ImageData};

const MODEL: &[u8] = include_bytes!("../model/seeta_fd_frontal_v1.0.bin");

/// A face box in full-resolution pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceBox {
    /// Left.
    pub x: f64,
    /// Top.
    pub y: f64,
    /// Width (the detector's boxes are square).
    pub w: f64,
    /// Height.
    pub h: f64,
    /// Detector score (higher is surer).
    pub score: f64,
}

impl FaceBox {
    /// Centre.
    pub fn centre(&self) -> (f64, f64) {
        (self.x + 0.5 * self.w, self.y + 0.5 * self.h)
    }
}

/// The detector and its scratch image.
pub struct FaceFinder {
    det: Box<dyn Detector>,
    small: Vec<u8>,
}

impl FaceFinder {
    /// Load the compiled-in model.
    pub fn new() -> Result<Self, crate::VisionError> {
        let model = rustface::read_model(MODEL)
            .map_err(|e| crate::VisionError::Unsupported(format!("face model: {e}")))?;
        let mut det = rustface::create_detector_with_model(model);
        det.set_min_face_size(40);
        det.set_score_thresh(2.0);
        det.set_pyramid_scale_factor(0.8);
        Ok(FaceFinder {
            det,
            small: Vec::new(),
        })
    }

    /// The largest face in the frame, if any (the whole frame at half size).
    pub fn detect(&mut self, f: &Frame) -> Option<FaceBox> {
        let s = if f.width.min(f.height) >= 360 { 2 } else { 1 };
        self.detect_in(f, (0, 0, f.width, f.height), s, 40, 4)
    }

    /// The largest face inside `region` (x, y, w, h), `shrink` pixels to a detector pixel,
    /// no smaller than `min_face` detector pixels (fewer pyramid levels: faster), the
    /// detector's windows `step` pixels apart.
    pub fn detect_in(
        &mut self,
        f: &Frame,
        region: (usize, usize, usize, usize),
        shrink: usize,
        min_face: u32,
        step: u32,
    ) -> Option<FaceBox> {
        self.det.set_slide_window_step(step, step);
        self.det.set_min_face_size(min_face.max(20));
        let s = shrink.max(1);
        let (rx, ry) = (region.0.min(f.width), region.1.min(f.height));
        let rw = region.2.min(f.width - rx);
        let rh = region.3.min(f.height - ry);
        let (w, h) = (rw / s, rh / s);
        if w < 40 || h < 40 {
            return None;
        }
        // Box-filter downscale: s×s pixels to one.
        self.small.resize(w * h, 0);
        let div = (s * s) as u32;
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0u32;
                for dy in 0..s {
                    let row = (ry + y * s + dy) * f.width + rx + x * s;
                    for v in &f.y[row..row + s] {
                        acc += *v as u32;
                    }
                }
                self.small[y * w + x] = (acc / div) as u8;
            }
        }
        let img = ImageData::new(&self.small, w as u32, h as u32);
        let faces = self.det.detect(&img);
        faces.iter().max_by_key(|fi| fi.bbox().width()).map(|fi| {
            let b = fi.bbox();
            FaceBox {
                x: rx as f64 + b.x() as f64 * s as f64,
                y: ry as f64 + b.y() as f64 * s as f64,
                w: b.width() as f64 * s as f64,
                h: b.height() as f64 * s as f64,
                score: fi.score(),
            }
        })
    }
}
