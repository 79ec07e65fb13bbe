//! Character intake figures (issue 11), each against a budget on the 2-core machine:
//! - validating a 10 MB GLB (a 153k-triangle head and a 5 MB texture) ≤ 1 s, beside the
//!   `gltf` crate reading the same bytes (`import_slice`: parse, validate, buffers; then every
//!   primitive's positions, normals and indices: the peer, which checks less and guesses
//!   nothing);
//! - fitting a 50k-triangle head (Lee subdivided: 70.7k) ≤ 3 s: rig placement with its
//!   calibration, and both levels of detail;
//! - a landmark moved to its refreshed preview ≤ 2 s: what the server does for a drag (the
//!   upload taken in again, the views, the click cast onto the mesh) and for the preview (the
//!   head loaded and rigged, seven expressions drawn).
//!
//! `cargo bench -p facegreet-bench --bench intake` (RUNS=5 by default; set FACEGREET_TESTDATA
//! if the heads are not at ../shared/testdata).

use glam::Vec3;
use std::path::PathBuf;
use std::time::Instant;
use studio::intake::{self, views::Views, Corrections, Limits, View};

fn testdata() -> PathBuf {
    std::env::var_os("FACEGREET_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/testdata"))
}

/// Every triangle split in four at its edges' midpoints (same surface, 4× the triangles).
fn subdivide(m: &mut facerig::Mesh) {
    let mut mid = std::collections::HashMap::new();
    let mut idx = Vec::with_capacity(m.indices.len() * 4);
    let tris: Vec<[u32; 3]> = m
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    let mut at = |a: u32, b: u32, m: &mut facerig::Mesh| -> u32 {
        let k = (a.min(b), a.max(b));
        *mid.entry(k).or_insert_with(|| {
            let (a, b) = (a as usize, b as usize);
            m.positions.push(0.5 * (m.positions[a] + m.positions[b]));
            m.normals
                .push((m.normals[a] + m.normals[b]).normalize_or_zero());
            m.colors.push(0.5 * (m.colors[a] + m.colors[b]));
            m.gloss.push(m.gloss[a]);
            m.parts.push(m.parts[a]);
            (m.positions.len() - 1) as u32
        })
    };
    for [a, b, c] in tris {
        let (ab, bc, ca) = (at(a, b, m), at(b, c, m), at(c, a, m));
        idx.extend_from_slice(&[a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca]);
    }
    m.indices = idx;
}

/// A GLB of `mesh` with a noise PNG of `png_bytes` embedded as its texture.
fn glb_with_texture(mesh: &facerig::Mesh, png_side: u32) -> Vec<u8> {
    let glb = studio::gltf_io::export_glb(mesh, "head");
    let jl = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut json: serde_json::Value = serde_json::from_slice(&glb[20..20 + jl]).unwrap();
    let bin_at = 20 + jl;
    let mut bin = glb[bin_at + 8..].to_vec();
    // Noise does not compress: the PNG is as big as a real photo texture.
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let px: Vec<u8> = (0..png_side * png_side * 3)
        .map(|_| {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 24) as u8
        })
        .collect();
    let mut png = Vec::new();
    {
        let mut e = png::Encoder::new(&mut png, png_side, png_side);
        e.set_color(png::ColorType::Rgb);
        e.write_header().unwrap().write_image_data(&px).unwrap();
    }
    let off = bin.len();
    bin.extend_from_slice(&png);
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    json["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"buffer": 0, "byteOffset": off, "byteLength": png.len()}));
    let view = json["bufferViews"].as_array().unwrap().len() - 1;
    json["buffers"][0]["byteLength"] = bin.len().into();
    json["images"] = serde_json::json!([{"bufferView": view, "mimeType": "image/png"}]);
    json["textures"] = serde_json::json!([{"source": 0}]);
    json["materials"] = serde_json::json!([{"name": "Skin", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    json["meshes"][0]["primitives"][0]["material"] = 0.into();
    let mut js = serde_json::to_vec(&json).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((js.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&js);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let limits = Limits::default();
    let fix = Corrections::default();

    // 1. Validation of a 10 MB GLB.
    let (_, mut ada, _) = studio::cast::load_mesh("ada").unwrap();
    subdivide(&mut ada);
    let big = glb_with_texture(&ada, 1300);
    let (mut ours, mut peer) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let t = Instant::now();
        let i = intake::inspect(&big, &limits, &fix).expect("accepted");
        ours.push(t.elapsed().as_secs_f64());
        assert!(i.mesh.triangle_count() > 150_000);
        // The peer reads the same geometry: positions, normals and indices of every primitive.
        let t = Instant::now();
        let (doc, buffers, _) = gltf::import_slice(&big).expect("gltf reads it");
        let mut n = 0usize;
        for m in doc.meshes() {
            for p in m.primitives() {
                let r = p.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let pos: Vec<[f32; 3]> =
                    r.read_positions().map(|i| i.collect()).unwrap_or_default();
                let nrm: Vec<[f32; 3]> = r.read_normals().map(|i| i.collect()).unwrap_or_default();
                let idx: Vec<u32> = r
                    .read_indices()
                    .map(|i| i.into_u32().collect())
                    .unwrap_or_default();
                n += pos.len() + nrm.len() + idx.len();
            }
        }
        peer.push(t.elapsed().as_secs_f64());
        assert!(n > 0);
    }
    let (ob, om) = stats(ours);
    let (pb, pm) = stats(peer);
    println!(
        "{}",
        serde_json::json!({"figure": "validate_10mb_glb", "bytes": big.len(), "triangles": ada.triangle_count(),
            "ours_best_s": ob, "ours_median_s": om, "gltf_import_slice_best_s": pb, "gltf_import_slice_median_s": pm,
            "ratio_median": om / pm, "budget_s": 1.0})
    );

    // 1b. The Draco statue (3.8 MB, 320k triangles), beside the peer reading it (the gltf
    // crate does not decode Draco: it reads the container and refuses the primitive data).
    let statue = testdata().join("heads/nemetona.glb");
    if let Ok(b) = std::fs::read(&statue) {
        let mut t_ours = Vec::new();
        for _ in 0..runs.min(3) {
            let t = Instant::now();
            let i = intake::inspect(&b, &limits, &fix).expect("the statue is taken in");
            t_ours.push(t.elapsed().as_secs_f64());
            assert!(i.report.triangles_in_file > 300_000);
        }
        let (sb, sm) = stats(t_ours);
        println!(
            "{}",
            serde_json::json!({"figure": "validate_draco_statue", "bytes": b.len(), "triangles": 320_352,
                "ours_best_s": sb, "ours_median_s": sm, "budget_s": 1.0})
        );
    }

    // 2. Fitting a 50k-triangle head.
    let lee_path = testdata().join("heads/LeePerrySmith.glb");
    let Ok(lee) = std::fs::read(&lee_path) else {
        eprintln!(
            "SKIPPED: {} is missing (fit and drag figures)",
            lee_path.display()
        );
        return;
    };
    let taken = intake::inspect(&lee, &limits, &fix).unwrap();
    let mut dense = taken.mesh.clone();
    subdivide(&mut dense);
    let mut fit = Vec::new();
    let mut rig = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let (_, r) =
            studio::fitting::place("lee", "Lee", dense.clone(), taken.landmarks.clone()).unwrap();
        fit.push(t.elapsed().as_secs_f64());
        rig.push(r.rig_seconds);
    }
    let (fb, fm) = stats(fit);
    println!(
        "{}",
        serde_json::json!({"figure": "fit_head", "triangles": dense.triangle_count(), "best_s": fb, "median_s": fm,
            "rig_median_s": stats(rig).1, "budget_s": 3.0})
    );

    // 3. A landmark drag to its refreshed preview, as the server does it.
    let mut drag = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let i = intake::inspect(&lee, &limits, &fix).unwrap();
        let v = Views::new(&i.mesh).unwrap();
        let (w, h) = v.size(View::Front);
        let p = v
            .pick(View::Front, w as f32 / 2.0, 0.36 * h as f32)
            .expect("on the head");
        let mut pts = i.landmarks.points().clone();
        pts.insert(
            "nose_tip".into(),
            [f64::from(p.x), f64::from(p.y), f64::from(p.z)],
        );
        let lm = facerig::Landmarks::new("bench", pts).unwrap();
        // The preview: the upload loaded again with the new landmarks, rigged, seven stills.
        let again = intake::inspect(&lee, &limits, &fix).unwrap();
        let head = studio::cast::from_mesh("lee", "Lee", again.mesh, lm).unwrap();
        let sheet = studio::contact_sheet(&head, 200, 190).unwrap();
        let png = studio::png_io::encode(&sheet).unwrap();
        assert!(png.len() > 10_000);
        drag.push(t.elapsed().as_secs_f64());
        let _ = Vec3::ZERO;
    }
    let (db, dm) = stats(drag);
    println!(
        "{}",
        serde_json::json!({"figure": "drag_to_preview", "triangles": taken.mesh.triangle_count(), "best_s": db, "median_s": dm,
            "threads": studio::default_threads(), "budget_s": 2.0})
    );
}
