//! Framing, lighting and drawing a head: stills, contact sheets and the render benchmark.

use crate::cast::{Head, Lod};
use crate::font;
use facerig::mesh::compute_normals;
use facerig::{Expression, ExpressionSpec, FacePose};
use glam::{Mat4, Vec3};
use raster::{Background, Camera, Frame, Lights, MeshRef, RenderStats, Renderer, Shading};

/// Head orientation (radians) applied about the neck.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeadMotion {
    /// Turn left/right.
    pub yaw: f32,
    /// Nod.
    pub pitch: f32,
    /// Tilt.
    pub roll: f32,
}

/// Reusable per-head drawing state.
pub struct Studio<'a> {
    head: &'a Head,
    renderer: Renderer,
    /// The level of detail drawn.
    lod: &'a Lod,
    camera: Camera,
    pivot: Vec3,
    background: Background,
    shading: Shading,
    disp: Vec<Vec3>,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    /// Positions and normals of the level's vertices (gathered; unused for the full mesh).
    lod_positions: Vec<Vec3>,
    lod_normals: Vec<Vec3>,
}

/// The default backdrop: a soft warm-to-cool vertical gradient (linear RGB).
pub fn default_background() -> Background {
    Background::Gradient(Vec3::new(0.30, 0.42, 0.62), Vec3::new(0.06, 0.08, 0.14))
}

impl<'a> Studio<'a> {
    /// Frame the face from its landmarks for a `width`×`height` picture.
    pub fn new(
        head: &'a Head,
        width: usize,
        height: usize,
        samples: usize,
        threads: usize,
    ) -> anyhow::Result<Self> {
        let renderer = Renderer::new(width, height, samples, threads)?;
        let lm = &head.landmarks;
        let top = lm.get("hairline").as_vec3();
        let bottom = lm.get("menton").as_vec3();
        let nose = lm.get("nose_tip").as_vec3();
        let ears = ((lm.get("ear_l") + lm.get("ear_r")) * 0.5).as_vec3();
        let face_h = (top - bottom).length();
        let centre = Vec3::new(nose.x, (top.y + bottom.y) * 0.5 + 0.1 * face_h, ears.z);
        let fov = 26f32.to_radians();
        // Fit ~1.45 face heights vertically.
        let dist = 1.45 * face_h * 0.5 / (fov * 0.5).tan() + (nose.z - ears.z);
        let eye = centre + Vec3::new(0.0, 0.05 * face_h, dist);
        let aspect = width as f32 / height as f32;
        let camera = Camera::look_at(eye, centre, fov, aspect, 0.1 * face_h, 20.0 * face_h);
        let pivot = Vec3::new(ears.x, bottom.y, ears.z);
        Ok(Self {
            head,
            lod: head.lod_for(height),
            renderer,
            camera,
            pivot,
            background: default_background(),
            shading: Shading::Studio(Lights::default()),
            disp: Vec::new(),
            positions: Vec::new(),
            normals: Vec::new(),
            lod_positions: Vec::new(),
            lod_normals: Vec::new(),
        })
    }

    /// Use Lambert + ambient shading (the benchmark workload).
    pub fn set_shading(&mut self, s: Shading) {
        self.shading = s;
    }

    /// Deform the mesh for a pose (positions and normals). Returns seconds spent deforming.
    pub fn pose(&mut self, pose: &FacePose) -> f64 {
        let t = std::time::Instant::now();
        self.head
            .rig
            .deform(pose, &mut self.disp, &mut self.positions);
        let d = t.elapsed().as_secs_f64();
        self.refresh();
        d
    }

    /// Take positions moved by other means than the rig (the faceunit yardstick's) as the
    /// posed mesh.
    pub fn show(&mut self, positions: &[Vec3]) {
        self.positions.clear();
        self.positions.extend_from_slice(positions);
        self.refresh();
    }

    /// Normals of the posed mesh, and the level's share of both.
    fn refresh(&mut self) {
        compute_normals(&self.positions, &self.lod.normal_indices, &mut self.normals);
        if !self.lod.is_full() {
            let v = &self.lod.vertices;
            self.lod_positions.clear();
            self.lod_positions
                .extend(v.iter().map(|&i| self.positions[i as usize]));
            self.lod_normals.clear();
            self.lod_normals
                .extend(v.iter().map(|&i| self.normals[i as usize]));
        }
    }

    /// Draw the last posed mesh; the renderer's counters of it.
    pub fn draw(&self, motion: HeadMotion, frame: &mut Frame) -> anyhow::Result<RenderStats> {
        let lod = self.lod;
        let (positions, normals) = if lod.is_full() {
            (&self.positions, &self.normals)
        } else {
            (&self.lod_positions, &self.lod_normals)
        };
        let model = Mat4::from_translation(self.pivot)
            * Mat4::from_euler(glam::EulerRot::YXZ, motion.yaw, motion.pitch, motion.roll)
            * Mat4::from_translation(-self.pivot);
        let mesh = MeshRef {
            positions,
            normals,
            colors: &lod.colors,
            gloss: Some(&lod.gloss),
            uvs: None,
            texture: None,
            indices: &lod.indices,
            late: Some(&lod.late),
            model,
        };
        let stats = self.renderer.render_into(
            &self.camera,
            &[mesh],
            &self.shading,
            &self.background,
            frame,
        )?;
        Ok(stats)
    }

    /// Where a model-space point lands in the picture, in pixel-index coordinates (pixel
    /// (i, j)'s centre is (i, j); y down), with the head turned by `motion`: the ground truth
    /// of synthetic tests.
    pub fn project(&self, p: Vec3, motion: HeadMotion, width: usize, height: usize) -> (f64, f64) {
        let model = Mat4::from_translation(self.pivot)
            * Mat4::from_euler(glam::EulerRot::YXZ, motion.yaw, motion.pitch, motion.roll)
            * Mat4::from_translation(-self.pivot);
        let c = self.camera.proj * self.camera.view * model * p.extend(1.0);
        let (x, y) = (c.x / c.w, c.y / c.w);
        (
            ((x + 1.0) * 0.5 * width as f32) as f64 - 0.5,
            ((1.0 - y) * 0.5 * height as f32) as f64 - 0.5,
        )
    }

    /// The last posed positions (the full mesh).
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Draw over another backdrop (tests paint it a colour nothing else has, to find holes).
    pub fn with_background(mut self, background: Background) -> Self {
        self.background = background;
        self
    }

    /// Draw another level of detail of the same head (the default follows the picture height).
    pub fn with_lod(mut self, lod: &'a Lod) -> Self {
        self.lod = lod;
        self
    }

    /// Pose and draw in one go.
    pub fn still(&mut self, pose: &FacePose, motion: HeadMotion) -> anyhow::Result<Frame> {
        self.pose(pose);
        self.drawn(motion)
    }

    /// Draw the last posed (or shown) mesh into a new frame.
    pub fn drawn(&self, motion: HeadMotion) -> anyhow::Result<Frame> {
        let mut f = Frame {
            width: 0,
            height: 0,
            rgba: Vec::new(),
        };
        self.draw(motion, &mut f)?;
        Ok(f)
    }
}

/// One render thread per core.
pub fn default_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// An empty sheet in the contact sheets' dark grey.
pub fn blank_sheet(width: usize, height: usize) -> Frame {
    let mut sheet = Frame {
        width,
        height,
        rgba: vec![0; width * height * 4],
    };
    for px in sheet.rgba.chunks_exact_mut(4) {
        px.copy_from_slice(&[24, 26, 32, 255]);
    }
    sheet
}

/// "happiness  corner +3.1  cheek +1.2 …": an expression's largest measured movements, as many as
/// fit in `width` pixels of the sheet's small font.
fn au_line(name: &str, m: &facerig::facs::Measure, width: usize) -> String {
    let mut v = [
        ("brow-in", m.inner_brow_raise),
        ("brow-out", m.outer_brow_raise),
        ("brow-gap", m.brow_gap),
        ("lid", m.upper_lid_raise),
        ("low-lid", m.lower_lid_raise),
        ("cheek", m.cheek_raise),
        ("corner", m.corner_raise),
        ("widen", m.mouth_widen),
        ("lip-up", m.upper_lip_raise),
        ("lips", m.lip_height),
        ("jaw", m.jaw_drop),
        ("nose", m.alar_raise),
        ("low-lip", m.lower_lip_raise),
    ];
    v.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let mut line = name.to_string();
    for (label, x) in v.iter().take(3).filter(|(_, x)| x.abs() >= 0.001) {
        let next = format!("{line}  {label} {:+.1}", 100.0 * x);
        if font::text_width(&next, 1) > width {
            break;
        }
        line = next;
    }
    line
}

/// A labelled contact sheet: neutral and the six expressions (like the paper's Figure 8).
pub fn contact_sheet(head: &Head, cell_w: usize, cell_h: usize) -> anyhow::Result<Frame> {
    let cols = 4;
    let rows = 2;
    let label_h = 28;
    let title_h = 36;
    let (w, h) = (cols * cell_w, title_h + rows * (cell_h + label_h));
    let mut sheet = blank_sheet(w, h);
    // Seven stills are cheap: the sheet shows the full mesh, whatever the cell size.
    let full = Lod::full(&head.mesh);
    let mut studio = Studio::new(head, cell_w, cell_h, 4, default_threads())?.with_lod(&full);
    let title = format!(
        "{} - {} muscles, {} triangles",
        head.name,
        22,
        head.mesh.triangle_count()
    );
    font::draw_text(&mut sheet, 10, 10, &title, 2, [235, 235, 240]);
    for (k, e) in Expression::ALL.iter().enumerate() {
        let frame = studio.still(
            &FacePose::expression(ExpressionSpec {
                expression: *e,
                intensity: 1.0,
            }),
            HeadMotion::default(),
        )?;
        let (cx, cy) = (
            (k % cols) * cell_w,
            title_h + (k / cols) * (cell_h + label_h),
        );
        for y in 0..cell_h {
            let src = &frame.rgba[y * cell_w * 4..(y + 1) * cell_w * 4];
            let d = ((cy + y) * w + cx) * 4;
            sheet.rgba[d..d + cell_w * 4].copy_from_slice(src);
        }
        let name = e.name();
        let tx = cx + (cell_w.saturating_sub(font::text_width(name, 2))) / 2;
        font::draw_text(&mut sheet, tx, cy + cell_h + 7, name, 2, [235, 235, 240]);
    }
    // Last cell: what each expression moves on this head, measured on its deformed mesh
    // (facerig::facs, % of the face's height), the largest three. It used to classify the
    // weight tables, which are the same for every head, so it printed the same 94-98 % for
    // every character (issue 33): not a measurement of the face shown.
    let (cx, cy) = (3 * cell_w, title_h + cell_h + label_h);
    font::draw_text(
        &mut sheet,
        cx + 8,
        cy + 16,
        "measured, % of face height:",
        1,
        [200, 200, 210],
    );
    let probe = facerig::facs::Probe::new(&head.mesh, &head.landmarks, &head.rig);
    let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
    head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
    for (k, e) in Expression::ALL[1..].iter().enumerate() {
        let pose = FacePose::expression(ExpressionSpec {
            expression: *e,
            intensity: 1.0,
        });
        head.rig.deform(&pose, &mut disp, &mut out);
        let line = au_line(
            e.name(),
            &probe.measure(&head.rig, &rest, &out),
            cell_w - 12,
        );
        font::draw_text(
            &mut sheet,
            cx + 8,
            cy + 34 + k * 14,
            &line,
            1,
            [200, 200, 210],
        );
    }
    Ok(sheet)
}
