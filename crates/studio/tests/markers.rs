//! The studio path by synthesis (paper §7, spec §7): no real marker clip exists, so we paint
//! the 43 markers on one of our own heads, drive it with known muscle tracks (expressions
//! plus speech), render, encode with our MP4 writer, decode with our reader, track the
//! markers and solve Eq. (11); then compare with the truth.

use facerig::{Expression, FacePose, MuscleWeights};
use movie::{Mp4Writer, VideoProfile, Voice};
use std::fs::File;
use std::io::{BufReader, BufWriter};
use studio::cast;
use studio::stage::{HeadMotion, Studio};
use vision::markers::{self, find_blobs, label, MarkerTracker, MARKERS};
use vision::series::pearson;

const W: usize = 640;
const H: usize = 480;
const FPS: u32 = 25;
const FRAMES: usize = 75;

/// The truth: expressions fading in and out, with a speech-like mouth on top, restricted to
/// the control points the markers stand for; frame 0 is neutral.
fn truth(k: usize, unknowns: &[(facerig::MuscleId, usize)]) -> MuscleWeights {
    let t = k as f64 / FPS as f64;
    let bump = |c: f64, w: f64| (-(t - c).powi(2) / (2.0 * w * w)).exp();
    let mix = [
        (Expression::Happiness, 0.9 * bump(0.7, 0.3)),
        (Expression::Surprise, 0.8 * bump(1.5, 0.25)),
        (Expression::Anger, 0.8 * bump(2.3, 0.3)),
        (Expression::Sadness, 0.5 * bump(2.7, 0.25)),
    ];
    let mut full = MuscleWeights::ZERO;
    for (e, a) in mix {
        full.add_scaled(&e.table().weights, a);
    }
    let ramp = (t / 0.2).min(1.0);
    let speech = 0.25 * (1.0 - (t * 2.0 * std::f64::consts::PI * 3.3).cos()) * ramp;
    let mut w = MuscleWeights::ZERO;
    for &u in unknowns {
        markers::apply(&mut w, u, markers::read(&full, u) * ramp);
    }
    let oo = markers::read(&w, (facerig::MuscleId::OrbicularisOris, 2));
    markers::apply(&mut w, (facerig::MuscleId::OrbicularisOris, 2), oo + speech);
    w
}

#[test]
#[allow(clippy::needless_range_loop)] // per-marker arrays in step
fn markers_on_a_rendered_face_give_back_its_muscle_weights() {
    // The reference head of the marker analysis, painted.
    let reference = studio::markers::reference().unwrap();
    let base = &reference.head;
    let lm = base.landmarks.clone();
    let model = studio::markers::place(base);
    assert_eq!(model.vertices, reference.model.vertices);
    let (mesh, painted) = studio::markers::paint(base, &model);
    // The triangles wholly inside each patch (the patch as drawn; counting the fringe
    // triangles by their painted share was no closer to what the tracker sees: 0.84 px
    // against 0.81).
    let tris: Vec<Vec<[u32; 3]>> = painted
        .iter()
        .map(|vs| {
            mesh.indices
                .chunks(3)
                .filter(|t| t.iter().all(|i| vs.contains(&(*i as usize))))
                .map(|t| [t[0], t[1], t[2]])
                .collect()
        })
        .collect();
    let head = cast::from_mesh("ada-markers", "Ada with markers", mesh, lm.clone()).unwrap();
    // The full mesh: a level of detail would blend the paint into the skin around it.
    let full = cast::Lod::full(&head.mesh);
    let mut studio = Studio::new(&head, W, H, 4, 2).unwrap().with_lod(&full);
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("markers.mp4");
    let profile = VideoProfile {
        width: W,
        height: H,
        fps: FPS,
        video_bps: 6_000_000,
        audio_bps: 64_000,
    };
    let silence = Voice {
        samples: vec![0.0; 44_100 * FRAMES / FPS as usize],
        rate: 44_100,
    };
    let mut wr = Mp4Writer::new(
        BufWriter::new(File::create(&clip).unwrap()),
        profile,
        &silence,
        dir.path(),
    )
    .unwrap();
    let unknowns = markers::unknowns();
    let mut truth_w = Vec::new();
    let mut truth_p: Vec<[(f64, f64); MARKERS]> = Vec::new();
    let motion = HeadMotion::default();
    for k in 0..FRAMES {
        let w = truth(k, &unknowns);
        let pose = FacePose {
            muscles: w,
            ..Default::default()
        };
        let f = studio.still(&pose, motion).unwrap();
        let pos = studio.positions();
        // Truth: where each painted patch is, as a camera sees it: the area-weighted centroid
        // of its triangles, projected (each triangle's projected area and centroid, so
        // foreshortening counts as it does in the picture).
        let mut p = [(0.0, 0.0); MARKERS];
        for m in 0..MARKERS {
            let (mut sx, mut sy, mut sa) = (0.0, 0.0, 0.0);
            for t in &tris[m] {
                let q = t.map(|i| studio.project(pos[i as usize], motion, W, H));
                let a = ((q[1].0 - q[0].0) * (q[2].1 - q[0].1)
                    - (q[2].0 - q[0].0) * (q[1].1 - q[0].1))
                    .abs()
                    * 0.5;
                sx += a * (q[0].0 + q[1].0 + q[2].0) / 3.0;
                sy += a * (q[0].1 + q[1].1 + q[2].1) / 3.0;
                sa += a;
            }
            p[m] = if sa > 0.0 {
                (sx / sa, sy / sa)
            } else {
                studio.project(pos[model.vertices[m] as usize], motion, W, H)
            };
        }
        truth_p.push(p);
        truth_w.push(w);
        wr.push(&f.rgba).unwrap();
    }
    wr.finish().unwrap();
    if let Ok(keep) = std::env::var("FACEGREET_KEEP_MARKERS") {
        std::fs::copy(&clip, keep).unwrap();
    }

    // Analysis: only the clip and the model's calibration are used from here on.
    let (reader, _) =
        vision::VideoReader::open(BufReader::new(File::open(&clip).unwrap())).unwrap();
    let mut tracker: Option<MarkerTracker> = None;
    let mut camera = None;
    let mut got_w = Vec::new();
    let mut scalar_w = Vec::new();
    let mut err2 = 0.0;
    let mut n_err = 0usize;
    let mut per_marker = [0.0f64; MARKERS];
    let mut frame_err = Vec::new();
    for (k, f) in reader.enumerate() {
        let f = f.unwrap();
        match tracker.as_mut() {
            None => {
                // Label the blobs of frame 0 against the rest layout (the "hand
                // initialisation" of §7.3, done by matching).
                let blobs = find_blobs(&f, (200.0, 110.0), 45.0, 4);
                let layout: Vec<(f64, f64)> = truth_p[0].to_vec();
                let labelled = label(&blobs, &layout);
                let found = labelled.iter().filter(|l| l.is_some()).count();
                let missing: Vec<String> = (0..MARKERS)
                    .filter(|&m| {
                        blobs
                            .iter()
                            .all(|b| (b.0 - layout[m].0).hypot(b.1 - layout[m].1) > 3.0)
                    })
                    .map(|m| format!("{} at {:?}", markers::LAYOUT[m].0, layout[m]))
                    .collect();
                assert_eq!(
                    found,
                    MARKERS,
                    "{} blobs, {found} labelled; no blob near {missing:?}",
                    blobs.len()
                );
                let mut start = [(0.0, 0.0); MARKERS];
                for m in 0..MARKERS {
                    start[m] = labelled[m].unwrap();
                }
                tracker = Some(MarkerTracker::new(&f, &start));
                camera = Some(model.camera(&start));
            }
            Some(t) => t.track(&f),
        }
        let t = tracker.as_ref().unwrap();
        let mut fe = 0.0;
        for m in 0..MARKERS {
            if t.seen[m] {
                // Motion from frame 0, as Eq. (11) uses it: the painted patch's projected
                // centroid and the blob's colour centroid differ by a constant sub-pixel
                // offset (vertex colours are interpolated), which is not tracking error.
                let a = (t.p[m].0 - t.p0[m].0, t.p[m].1 - t.p0[m].1);
                let b = (
                    truth_p[k][m].0 - truth_p[0][m].0,
                    truth_p[k][m].1 - truth_p[0][m].1,
                );
                let e = (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2);
                err2 += e;
                per_marker[m] += e;
                fe += e;
                n_err += 1;
            }
        }
        frame_err.push((fe / MARKERS as f64).sqrt());
        let dp = t.displacements();
        let cam = camera.as_ref().unwrap();
        if k == 0 {
            eprintln!(
                "camera distance {:.2} temple distances",
                1.0 / cam.kappa() / {
                    let r = model.rest();
                    (r[34] - r[35]).length() as f64
                }
            );
        }
        got_w.push(model.solve(&dp, cam));
        scalar_w.push(model.solve_scalar(&dp));
    }
    assert_eq!(got_w.len(), FRAMES);
    let rms = (err2 / n_err as f64).sqrt();
    eprintln!(
        "per-frame RMS: {:?}",
        frame_err
            .iter()
            .step_by(5)
            .map(|e| format!("{e:.2}"))
            .collect::<Vec<_>>()
    );
    for m in 0..MARKERS {
        let e = (per_marker[m] / FRAMES as f64).sqrt();
        if e > 0.5 {
            eprintln!("  marker {} ({}) {e:.2} px", m + 1, markers::LAYOUT[m].0);
        }
    }
    // Pooled over every (frame, control point) with motion, and per control point.
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut per = Vec::new();
    for &u in &unknowns {
        let x: Vec<f64> = truth_w.iter().map(|w| markers::read(w, u)).collect();
        let y: Vec<f64> = got_w.iter().map(|w| markers::read(w, u)).collect();
        let spread = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - x.iter().cloned().fold(f64::INFINITY, f64::min);
        if spread > 0.05 {
            per.push((u, pearson(&x, &y)));
            a.extend(x);
            b.extend(y);
        }
    }
    let pooled = pearson(&a, &b);
    // The lip parameters (spec §8.3) the markers give: the lip model fitted to the reference
    // head's outer-lip loop as the solved weights deform it, against the same for the truth.
    let rig = &base.rig;
    let lips = |w: &MuscleWeights| {
        let pose = FacePose {
            muscles: *w,
            ..Default::default()
        };
        let (mut d, mut pos) = (Vec::new(), Vec::new());
        rig.deform(&pose, &mut d, &mut pos);
        let l = facerig::lipgain::measure(rig, &pos);
        [l.w, l.h1, l.h2, l.x_off]
    };
    let lt: Vec<[f64; 4]> = truth_w.iter().map(lips).collect();
    let lg: Vec<[f64; 4]> = got_w.iter().map(lips).collect();
    let mut lip_r = Vec::new();
    for (k, name) in ["w", "h1", "h2", "x_off"].iter().enumerate() {
        // The Cupid's bow has no offset where the upper lip is flattened (h₂ near 0 in the
        // broad smile: the fit's x_off is then anything, 0 or 1.3, on truth and estimate
        // alike); it is compared where the bow is there.
        let frames: Vec<usize> = (0..FRAMES)
            .filter(|&f| k != 3 || lt[f][2].min(lg[f][2]) > 0.25 * lt[0][2])
            .collect();
        let x: Vec<f64> = frames.iter().map(|&f| lt[f][k]).collect();
        let y: Vec<f64> = frames.iter().map(|&f| lg[f][k]).collect();
        let spread = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - x.iter().cloned().fold(f64::INFINITY, f64::min);
        // Only the parameters the performance moves (by more than 2 % of the rest width).
        if spread > 0.02 * lt[0][0] {
            let r = pearson(&x, &y);
            eprintln!(
                "lip {name}: r = {r:.3} over {} frames (spread {spread:.3})",
                frames.len()
            );
            lip_r.push((*name, r));
        }
    }
    // The paper's own Eq. (11), one marker per control point, for the record: the stacked
    // solve is what the analysis uses because this is far worse.
    let (mut sa, mut sb) = (Vec::new(), Vec::new());
    for &u in &unknowns {
        let x: Vec<f64> = truth_w.iter().map(|w| markers::read(w, u)).collect();
        let spread = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - x.iter().cloned().fold(f64::INFINITY, f64::min);
        if spread > 0.05 {
            sb.extend(scalar_w.iter().map(|w| markers::read(w, u)));
            sa.extend(x);
        }
    }
    eprintln!(
        "per-marker Eq. (11) (no stacking): r = {:.3} pooled",
        pearson(&sa, &sb)
    );
    let mut rs: Vec<f64> = per.iter().map(|p| p.1).collect();
    rs.sort_by(f64::total_cmp);
    eprintln!(
        "marker RMS {rms:.3} px over {n_err} sightings; muscle weights r = {pooled:.3} pooled, \
         median {:.3}, worst {:.3} over {} moving control points",
        rs[rs.len() / 2],
        rs[0],
        rs.len()
    );
    for (u, r) in &per {
        eprintln!("  {}.w{} r = {r:.3}", u.0.abbr(), u.1);
    }
    // Issue 13 asks 0.5 px and r ≥ 0.95. This build: 0.33 px, r 0.985 pooled, median 0.995,
    // worst 0.83 (FO_L ω₀). When AU6's lifted fat point grew (issue 12) and set the solve's
    // damping, FO_L fell to 0.58 and the pooled r to 0.959; the damping now follows the
    // contraction points alone (`MarkerModel::damping_scale`). Two fixes got it there from 0.90: the mouth ring on the lips (OO
    // ω₂, which carries the speech, moved no marker while the ring ran inside the head), and
    // the fat points tied to their contraction by the AU basis (FI ω₁ and FO ω₁ move the skin
    // toward the camera; untied they read r −0.7 to 0 and the pooled r was 0.953).
    assert!(rms <= 0.45, "marker positions {rms:.3} px RMS");
    // The product path: `analyze` with markers on the same clip writes the weights as the
    // message's expression track.
    let out = dir.path().join("analysed");
    let opts = studio::analysis::AnalyzeOptions {
        markers: true,
        ..Default::default()
    };
    let report = studio::analysis::analyze(&clip, &out, &opts, &mut |_, _| true).unwrap();
    assert_eq!(report.markers, Some(MARKERS));
    let msg =
        tracks::Message::from_json(&std::fs::read_to_string(out.join("message.json")).unwrap())
            .unwrap();
    let Some(tracks::ExpressionTrack::Muscles { frames, .. }) = msg.expression else {
        panic!("no muscle track in the message");
    };
    assert_eq!(frames.len(), FRAMES);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for &u in &unknowns {
        x.extend(truth_w.iter().map(|w| markers::read(w, u)));
        y.extend(frames.iter().map(|w| markers::read(w, u)));
    }
    let r_cli = pearson(&x, &y);
    eprintln!("analyze --markers: r = {r_cli:.3} over every control point");
    assert!(r_cli >= 0.95, "r = {r_cli:.3}");
    // Spec §6 on the tracked weights: each expression the truth holds is recognised where it
    // peaks (happiness 0.7 s, surprise 1.5 s, anger 2.3 s, sadness 2.7 s at 0.5 under anger's
    // tail).
    let spans = &report.expressions;
    eprintln!("expressions recognised: {spans:?}");
    for (e, peak) in [
        (Expression::Happiness, 0.7),
        (Expression::Surprise, 1.5),
        (Expression::Anger, 2.3),
        (Expression::Sadness, 2.7),
    ] {
        assert!(
            spans
                .iter()
                .any(|s| s.expression == e && s.start <= peak && peak <= s.end),
            "{e} at {peak} s not recognised: {spans:?}"
        );
    }
    // Nothing is recognised before the face moves (the truth ramps in over 0.2 s) or as an
    // expression the truth never shows.
    for s in spans {
        assert!(s.start >= 0.2, "{s:?} before the face moves");
        assert!(
            [
                Expression::Happiness,
                Expression::Surprise,
                Expression::Anger,
                Expression::Sadness
            ]
            .contains(&s.expression),
            "{s:?} is not in the performance"
        );
    }
    let csv = std::fs::read_to_string(out.join("expressions.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        FRAMES + 1,
        "a header and one row per frame"
    );
    assert!(pooled >= 0.95, "muscle weights r = {pooled:.3}");
    let median = rs[rs.len() / 2];
    assert!(median >= 0.98, "median per-control-point r = {median:.3}");
    // The lips the performance moves, as the markers give them (issue 13: r ≥ 0.95).
    assert!(
        lip_r.len() >= 2,
        "the performance moves the lips: {lip_r:?}"
    );
    for (name, r) in &lip_r {
        assert!(*r >= 0.95, "lip {name}: r = {r:.3}");
    }
    // Every control point that moves follows its truth, the weakest seen ones included. The
    // weakest is FO_L (ω₀ and ω₁), and it is fragile: a 0.1 % change of the mouth ring's gain
    // moved it from 0.90 / 0.82 to 0.74 / 0.63 while FO_R stayed at 0.99.
    assert!(rs[0] >= 0.5, "worst per-control-point r = {:.3}", rs[0]);
}
