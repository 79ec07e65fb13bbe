//! The intake, as a specification: real files from `../shared/testdata/heads` (skipped with a
//! message when absent, failed when `FACEGREET_REQUIRE_TESTDATA` is set), our own cast exported
//! as GLB, and small malicious files written here.

use super::*;
use crate::cast;
use crate::gltf_io::export_glb;

fn head(name: &str) -> Option<Vec<u8>> {
    let p = cast::testdata_dir().map(|d| d.join("heads").join(name));
    match p.filter(|p| p.exists()) {
        Some(p) => Some(std::fs::read(p).expect("readable")),
        None => {
            assert!(
                std::env::var_os("FACEGREET_REQUIRE_TESTDATA").is_none(),
                "../shared/testdata/heads/{name} is required"
            );
            eprintln!("SKIPPED: ../shared/testdata/heads/{name} is not beside the checkout");
            None
        }
    }
}

/// Mean and worst distance of the guesses from a reference set, over the inter-ocular
/// distance (eye centre to eye centre), after bringing the reference to the intake's frame by
/// the nose tip and the face height.
fn errors(guess: &Landmarks, truth: &Landmarks) -> (f64, f64, String) {
    let fh = |l: &Landmarks| l.get("nasion").y - l.get("menton").y;
    let k = fh(guess) / fh(truth);
    let (gt, tt) = (guess.get("nose_tip"), truth.get("nose_tip"));
    let iod = {
        let c = |l: &Landmarks, s: &str| 0.5 * (l.sided("eye_inner", s) + l.sided("eye_outer", s));
        (c(guess, "l") - c(guess, "r")).length()
    };
    let mut sum = 0.0;
    let mut worst = (0.0, String::new());
    for n in facerig::landmarks::REQUIRED {
        let t = (truth.get(n) - tt) * k + gt;
        let e = (guess.get(n) - t).length() / iod;
        sum += e;
        if e > worst.0 {
            worst = (e, n.to_string());
        }
    }
    (sum / 32.0, worst.0, worst.1)
}

#[test]
fn the_scanned_head_gets_landmarks_near_the_hand_placed_ones_and_a_rig() {
    let Some(bytes) = head("LeePerrySmith.glb") else {
        return;
    };
    let t = std::time::Instant::now();
    let got = inspect(&bytes, &Limits::default(), &Corrections::default()).expect("accepted");
    eprintln!("intake of Lee: {:?}", t.elapsed());
    let truth = Landmarks::from_json(super::SCAN_LANDMARKS).expect("hand landmarks");
    let (mean, worst, which) = errors(&got.landmarks, &truth);
    eprintln!(
        "Lee: mean {mean:.3} IOD, worst {worst:.3} IOD ({which}); changes {:?}",
        got.report.changes
    );
    // A landmark a quarter of the eye spacing off still places every muscle on the right
    // feature (the zones are larger than that); the admin drags the rest.
    assert!(mean < 0.25, "mean error {mean:.3} IOD");
    let rig = facerig::Rig::build(&got.mesh, &got.landmarks);
    assert!(rig.is_ok(), "{:?}", rig.err());
}

#[test]
fn the_built_in_cast_exported_as_glb_comes_back_with_its_landmarks() {
    for id in ["ada", "kofi", "mei"] {
        let (_, mesh, truth) = cast::load_mesh(id).expect("cast");
        let glb = export_glb(&mesh, id);
        let got = inspect(&glb, &Limits::default(), &Corrections::default()).expect("accepted");
        let (mean, worst, which) = errors(&got.landmarks, &truth);
        eprintln!("{id}: mean {mean:.3} IOD, worst {worst:.3} IOD ({which})");
        assert!(mean < 0.2, "{id}: mean error {mean:.3} IOD");
        assert!(
            facerig::Rig::build(&got.mesh, &got.landmarks).is_ok(),
            "{id}"
        );
    }
}

#[test]
fn a_face_turned_away_or_scaled_is_turned_back_and_scaled_and_the_report_says_so() {
    let (_, mut mesh, _) = cast::load_mesh("ada").expect("cast");
    for p in &mut mesh.positions {
        // VRM 0.x faces −z; and metres instead of our units.
        *p = glam::Vec3::new(-p.x, p.y, -p.z) * 0.1;
    }
    let got = inspect(
        &export_glb(&mesh, "ada"),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("accepted");
    let c = got.report.changes.join("; ");
    assert!(c.contains("turned 180°"), "{c}");
    assert!(c.contains("scaled ×"), "{c}");
    let lm = &got.landmarks;
    assert!(
        lm.get("nose_tip").z > lm.get("ear_l").z,
        "the nose is in front"
    );
}

/// A cast head turned `deg` about the vertical, taken in as an upload; its true landmarks.
fn inspect_turned(id: &str, deg: f32) -> (Intake, Landmarks) {
    let (_, mut mesh, truth) = cast::load_mesh(id).expect("cast");
    let r = glam::Mat3::from_rotation_y(deg.to_radians());
    for p in &mut mesh.positions {
        *p = r * *p;
    }
    let got = inspect(
        &export_glb(&mesh, id),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("accepted");
    (got, truth)
}

/// The degrees of a report line "turned N° …".
fn turned_degrees(change: &str) -> Option<f32> {
    change
        .strip_prefix("turned ")
        .and_then(|r| r.split('°').next())
        .and_then(|v| v.parse::<f32>().ok())
}

#[test]
fn a_face_turned_part_of_the_way_is_turned_to_face_ahead_before_its_landmarks() {
    // A sculptor's pose: the head looking 15° to its left. The mean face is laid on the
    // front view symmetrically, so a turned face got its far mouth corner on the cheek.
    // Amara at 24° was rigged from the side (the detector also sees her profile there), and
    // Rosa at 15° was refused as not a face.
    for (id, deg) in [
        ("amara", 15.0f32),
        ("walter", -12.0),
        ("amara", 24.0),
        ("rosa", 15.0),
    ] {
        let (got, truth) = inspect_turned(id, deg);
        let c = got.report.changes.join("; ");
        let turn = got
            .report
            .changes
            .iter()
            .find_map(|c| turned_degrees(c))
            .unwrap_or_else(|| panic!("{id}: not turned: {c}"));
        assert!(
            (turn - deg.abs()).abs() <= 3.0,
            "{id}: turned {turn}° for {deg}°: {c}"
        );
        let side = if deg > 0.0 { "left" } else { "right" };
        assert!(c.contains(&format!("to its {side}")), "{id}: {c}");
        // Mouth corners and eyes either side of the midline by the same amount.
        let lm = &got.landmarks;
        let x0 = lm.get("nose_tip").x;
        let iod = (lm.get("eye_outer_l") - lm.get("eye_outer_r")).length();
        for p in ["mouth_corner", "eye_outer", "brow_outer"] {
            let (l, r) = (lm.sided(p, "l").x - x0, x0 - lm.sided(p, "r").x);
            assert!((l - r).abs() < 0.12 * iod, "{id} {p}: {l:.3} and {r:.3}");
        }
        let (mean, _, _) = errors(&got.landmarks, &truth);
        assert!(mean < 0.25, "{id}: mean error {mean:.3} IOD");
    }
}

/// A face turned a quarter and part of the way more (here 90° + 15° and −90° − 12°) is turned
/// back by both: the fine turn is measured on views that have taken the quarter turn.
#[test]
fn a_face_turned_a_quarter_and_more_is_turned_back_by_both() {
    for (id, deg) in [("kenji", 105.0f32), ("walter", -102.0)] {
        let (got, truth) = inspect_turned(id, deg);
        let c = got.report.changes.join("; ");
        assert!(
            c.contains("turned 90°") || c.contains("turned 270°"),
            "{id}: {c}"
        );
        let fine = got
            .report
            .changes
            .iter()
            .filter(|c| c.contains("looked that far"))
            .find_map(|c| turned_degrees(c))
            .unwrap_or_else(|| panic!("{id}: no fine turn: {c}"));
        let want = deg.abs() - 90.0;
        assert!(
            (fine - want).abs() <= 3.0,
            "{id}: turned {fine}° for {want}°: {c}"
        );
        let (mean, _, _) = errors(&got.landmarks, &truth);
        assert!(mean < 0.25, "{id}: mean error {mean:.3} IOD");
    }
}

#[test]
fn a_sphere_with_a_skeleton_is_refused_as_not_a_face() {
    let Some(bytes) = head("sphere.vrm") else {
        return;
    };
    match inspect(&bytes, &Limits::default(), &Corrections::default()) {
        Err(Refusal::NotAFace(why)) => eprintln!("sphere.vrm: {why}"),
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("a sphere was taken for a face"),
    }
}

/// The statue (Draco geometry, WebP textures, 320k triangles, a bust with horns and a face
/// turned a little): the geometry is decoded, the face found by the detector on the front
/// view, and the rig placed.
#[test]
fn a_draco_compressed_statue_is_decoded_and_its_face_found() {
    let Some(bytes) = head("nemetona.glb") else {
        return;
    };
    let t = std::time::Instant::now();
    let got = inspect(&bytes, &Limits::default(), &Corrections::default()).expect("accepted");
    eprintln!("nemetona: {:?}, {:?}", t.elapsed(), got.report.changes);
    assert!(got.report.changes.iter().any(|c| c.contains("Draco")));
    assert!(got.report.triangles_in_file > 300_000);
    assert!(got.report.triangles > 100_000, "the head is kept whole");
    let lm = &got.landmarks;
    // The nose is in front of the eyes, the mouth below the nose, the chin below the mouth.
    assert!(lm.get("nose_tip").z > lm.get("eye_inner_l").z);
    assert!(lm.get("mouth_line").y < lm.get("nose_tip").y);
    assert!(lm.get("menton").y < lm.get("mouth_line").y);
    assert!(facerig::Rig::build(&got.mesh, &got.landmarks).is_ok());
}

/// A GLB from JSON and a binary chunk.
fn glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(json).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + js.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((js.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&js);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(&bin);
    }
    out
}

fn triangle_json(uri: Option<&str>) -> serde_json::Value {
    let mut buffer = serde_json::json!({"byteLength": 36});
    if let Some(u) = uri {
        buffer["uri"] = u.into();
    }
    serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [buffer]
    })
}

fn tri_bin() -> Vec<u8> {
    [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect()
}

fn refusal(bytes: &[u8]) -> Refusal {
    inspect(bytes, &Limits::default(), &Corrections::default())
        .err()
        .expect("refused")
}

#[test]
fn a_file_that_points_at_another_file_is_refused_without_reading_it() {
    for uri in [
        "file:///etc/passwd",
        "../../etc/passwd",
        "http://127.0.0.1:9/x.bin",
        "buffer.bin",
    ] {
        let e = refusal(&glb(&triangle_json(Some(uri)), &[]));
        assert!(matches!(e, Refusal::ExternalUri(_)), "{uri}: {e}");
        assert!(e.to_string().contains("self-contained"), "{e}");
    }
    let mut j = triangle_json(None);
    j["images"] = serde_json::json!([{"uri": "file:///etc/shadow"}]);
    assert!(matches!(
        refusal(&glb(&j, &tri_bin())),
        Refusal::ExternalUri(_)
    ));
}

#[test]
fn a_huge_png_header_is_refused_before_decoding() {
    let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
    png.extend(50_000u32.to_be_bytes());
    png.extend(50_000u32.to_be_bytes());
    png.extend([8, 6, 0, 0, 0]);
    let mut bin = tri_bin();
    let off = bin.len();
    bin.extend(&png);
    let mut j = triangle_json(None);
    j["bufferViews"] = serde_json::json!([
        {"buffer": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": off, "byteLength": png.len()}
    ]);
    j["buffers"][0]["byteLength"] = bin.len().into();
    j["images"] = serde_json::json!([{"bufferView": 1, "mimeType": "image/png"}]);
    let e = refusal(&glb(&j, &bin));
    assert!(
        matches!(e, Refusal::ImageTooLarge { width: 50_000, .. }),
        "{e}"
    );
}

#[test]
fn lying_lengths_truncation_and_other_files_are_refused_with_reasons() {
    let good = glb(&triangle_json(None), &tri_bin());
    // The JSON chunk says it is longer than the file.
    let mut lie = good.clone();
    lie[12..16].copy_from_slice(&1_000_000u32.to_le_bytes());
    assert!(
        matches!(refusal(&lie), Refusal::ChunkLies(_)),
        "{}",
        refusal(&lie)
    );
    // Cut short.
    let cut = &good[..good.len() - 10];
    assert!(
        matches!(refusal(cut), Refusal::Truncated(_)),
        "{}",
        refusal(cut)
    );
    // A bufferView past its buffer.
    let mut j = triangle_json(None);
    j["bufferViews"][0]["byteLength"] = 4000.into();
    assert!(matches!(
        refusal(&glb(&j, &tri_bin())),
        Refusal::ChunkLies(_)
    ));
    // Nothing, or another kind of file.
    assert_eq!(refusal(b""), Refusal::Empty);
    assert!(refusal(b"\x89PNG\r\n\x1a\n....")
        .to_string()
        .contains("PNG"));
    assert!(refusal(b"Kaydara FBX Binary").to_string().contains("FBX"));
}

#[test]
fn ten_thousand_meshes_are_refused_before_any_is_read() {
    let mut j = triangle_json(None);
    let n = 10_000;
    j["nodes"] = (0..n).map(|_| serde_json::json!({"mesh": 0})).collect();
    j["scenes"][0]["nodes"] = (0..n).collect();
    j["meshes"] = (0..n)
        .map(|_| serde_json::json!({"primitives": [{"attributes": {"POSITION": 0}}]}))
        .collect();
    let e = refusal(&glb(&j, &tri_bin()));
    assert!(matches!(e, Refusal::TooMany { .. }), "{e}");
}

#[test]
fn a_triangle_is_a_valid_file_but_not_a_face() {
    let e = refusal(&glb(&triangle_json(None), &tri_bin()));
    assert!(matches!(e, Refusal::NotAFace(_)), "{e}");
}

/// The robot (CC0, Quaternius) is refused: its head is a helmet with a screen, and the muscles
/// of a human face have nothing to pull. Its own morph targets (Angry, Surprised, Sad) are the
/// way to animate it, which is not this rig.
#[test]
fn the_robot_is_refused_with_the_reason_that_it_has_no_human_face() {
    let Some(bytes) = head("RobotExpressive.glb") else {
        return;
    };
    match inspect(&bytes, &Limits::default(), &Corrections::default()) {
        Err(Refusal::NotAFace(why)) => {
            eprintln!("robot: {why}");
            assert!(why.contains("no human face"), "{why}");
        }
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(i) => panic!("the robot was taken for a face: {:?}", i.report.changes),
    }
}

/// The JSON and BIN of a GLB we made.
fn split(glb: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let jl = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&glb[20..20 + jl]).unwrap();
    (json, glb[20 + jl + 8..].to_vec())
}

#[test]
fn parts_are_recognised_by_their_names() {
    use super::scene::kind_from_names;
    for (names, kind) in [
        (&["EyeIris", "", ""][..], Kind::Eye),
        (&["F00_000_00_EyeWhite_00_EYE", "", ""], Kind::Eye),
        (&["", "Eyelashes", ""], Kind::Lashes),
        (&["Hair_001", "", ""], Kind::Hair),
        (&["", "teeth_upper", ""], Kind::Teeth),
        (&["Tongue", "", ""], Kind::Tongue),
        (&["", "", "Shirt"], Kind::Clothes),
        (&["Glasses", "", ""], Kind::Accessory),
        (&["FaceMouth", "", ""], Kind::Skin),
        (&["Material.002", "LeePerrySmith", ""], Kind::Skin),
    ] {
        assert_eq!(kind_from_names(names).0, kind, "{names:?}");
    }
}

#[test]
fn quantized_positions_are_read_as_glb_says() {
    // KHR_mesh_quantization: positions as normalised i16, the node's scale and offset bring
    // them back (what `gltf-transform quantize` writes).
    let (_, mesh, truth) = cast::load_mesh("ada").expect("cast");
    let (lo, hi) = mesh.bounds();
    let centre = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo).max_element();
    let (mut json, mut bin) = split(&export_glb(&mesh, "ada"));
    let off = bin.len();
    for p in &mesh.positions {
        for c in ((*p - centre) / half).to_array() {
            bin.extend(((c * 32767.0).round() as i16).to_le_bytes());
        }
        bin.extend([0u8, 0]); // glTF aligns each element to 4 bytes
    }
    json["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({
            "buffer": 0, "byteOffset": off, "byteLength": mesh.positions.len() * 8, "byteStride": 8
        }));
    let view = json["bufferViews"].as_array().unwrap().len() - 1;
    json["accessors"][0] = serde_json::json!({
        "bufferView": view, "componentType": 5122, "normalized": true,
        "count": mesh.positions.len(), "type": "VEC3"
    });
    json["buffers"][0]["byteLength"] = bin.len().into();
    json["nodes"][0]["scale"] = serde_json::json!([half, half, half]);
    json["nodes"][0]["translation"] = serde_json::json!(centre.to_array());
    json["extensionsUsed"] = serde_json::json!(["KHR_mesh_quantization"]);
    json["extensionsRequired"] = serde_json::json!(["KHR_mesh_quantization"]);
    let got = inspect(
        &glb(&json, &bin),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("quantized file accepted");
    let (mean, _, _) = errors(&got.landmarks, &truth);
    assert!(mean < 0.2, "mean error {mean:.3} IOD");
    assert!(got
        .report
        .extensions
        .contains(&"KHR_mesh_quantization".to_string()));
}

#[test]
fn vrm_licence_metadata_is_read_and_shown() {
    let (_, mesh, _) = cast::load_mesh("mei").expect("cast");
    let (mut json, bin) = split(&export_glb(&mesh, "mei"));
    json["extensionsUsed"] = serde_json::json!(["VRM"]);
    json["extensions"] = serde_json::json!({"VRM": {"meta": {
        "title": "Mei", "author": "facegreet", "licenseName": "CC_BY",
        "otherLicenseUrl": "https://example.org/licence", "commercialUssageName": "Allow"
    }}});
    let got = inspect(
        &glb(&json, &bin),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("accepted");
    let vrm = got.report.vrm.expect("VRM meta");
    assert_eq!(vrm.version, "0.x");
    assert_eq!(vrm.title, "Mei");
    assert!(
        vrm.licence.contains("CC_BY") && vrm.licence.contains("example.org"),
        "{vrm:?}"
    );
    assert!(vrm
        .notes
        .iter()
        .any(|n| n.contains("commercialUssageName: Allow")));
    assert_eq!(got.report.format, "VRM 0.x");
}

#[test]
fn a_full_body_keeps_its_head_and_named_parts_are_recognised() {
    // Ada on a body: a tall box for a torso and legs below the neck, clothes by name, and the
    // head's eyes as their own mesh named "Eyes".
    let (_, mesh, truth) = cast::load_mesh("ada").expect("cast");
    let (lo, hi) = mesh.bounds();
    let w = hi.x - lo.x;
    let mut body = facerig::Mesh::default();
    // A torso as deep as the back half of the head (its front well behind the chin).
    let (x0, x1, z0, z1) = (lo.x - 0.2 * w, hi.x + 0.2 * w, lo.z, 0.5 * (lo.z + hi.z));
    let (y1, y0) = (lo.y, lo.y - 6.0 * (hi.y - lo.y));
    let v = [
        glam::Vec3::new(x0, y0, z0),
        glam::Vec3::new(x1, y0, z0),
        glam::Vec3::new(x1, y1, z0),
        glam::Vec3::new(x0, y1, z0),
        glam::Vec3::new(x0, y0, z1),
        glam::Vec3::new(x1, y0, z1),
        glam::Vec3::new(x1, y1, z1),
        glam::Vec3::new(x0, y1, z1),
    ];
    body.positions = v.to_vec();
    body.normals = vec![glam::Vec3::Z; 8];
    body.colors = vec![glam::Vec3::splat(0.3); 8];
    body.gloss = vec![0.1; 8];
    body.parts = vec![facerig::Part::Skin; 8];
    body.indices = vec![
        0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6, 0, 4, 5, 0, 5, 1, 3, 2, 6, 3, 6, 7, 0, 3, 7, 0, 7, 4,
        1, 5, 6, 1, 6, 2,
    ];
    let body_glb = export_glb(&body, "Body");
    let (mut json, mut bin) = split(&export_glb(&mesh, "Head"));
    let (bj, bb) = split(&body_glb);
    // Append the body's buffer views and accessors after the head's.
    let off = bin.len();
    bin.extend(&bb);
    let nv = json["bufferViews"].as_array().unwrap().len();
    let na = json["accessors"].as_array().unwrap().len();
    for mut view in bj["bufferViews"].as_array().unwrap().clone() {
        view["byteOffset"] = (view["byteOffset"].as_u64().unwrap() as usize + off).into();
        json["bufferViews"].as_array_mut().unwrap().push(view);
    }
    for mut a in bj["accessors"].as_array().unwrap().clone() {
        a["bufferView"] = (a["bufferView"].as_u64().unwrap() as usize + nv).into();
        json["accessors"].as_array_mut().unwrap().push(a);
    }
    json["buffers"][0]["byteLength"] = bin.len().into();
    json["meshes"].as_array_mut().unwrap().push(serde_json::json!({"name": "Body", "primitives": [{
        "attributes": {"POSITION": na, "NORMAL": na + 1, "COLOR_0": na + 2}, "indices": na + 3, "mode": 4
    }]}));
    json["nodes"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"mesh": 1, "name": "Body"}));
    json["scenes"][0]["nodes"] = serde_json::json!([0, 1]);
    let got = inspect(
        &glb(&json, &bin),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("accepted");
    let c = got.report.changes.join("; ");
    assert!(c.contains("kept the head of a full body"), "{c}");
    // The body below the cut is gone from the parts.
    assert!(got
        .report
        .parts
        .iter()
        .all(|p| p.name != "Body" || p.triangles < 12));
    let (mean, _, _) = errors(&got.landmarks, &truth);
    assert!(mean < 0.25, "mean error {mean:.3} IOD");
}

#[test]
fn meshopt_compressed_geometry_is_decoded() {
    // EXT_meshopt_compression as gltfpack writes it: the views' data in a compressed buffer,
    // a fallback buffer with no bytes, positions (stride 12) and triangles (u32) encoded.
    let (_, mesh, truth) = cast::load_mesh("kofi").expect("cast");
    let (mut json, bin) = split(&export_glb(&mesh, "kofi"));
    let pos: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let vpos = meshopt::encode_vertex_buffer(&pos).unwrap();
    let vidx = meshopt::encode_index_buffer(&mesh.indices, mesh.positions.len()).unwrap();
    let mut packed = vpos.clone();
    while !packed.len().is_multiple_of(4) {
        packed.push(0);
    }
    let idx_off = packed.len();
    packed.extend(&vidx);
    let mut all = bin.clone();
    let packed_off = all.len();
    all.extend(&packed);
    json["buffers"] = serde_json::json!([
        {"byteLength": all.len()},
        {"byteLength": mesh.positions.len() * 12 + mesh.indices.len() * 4,
         "extensions": {"EXT_meshopt_compression": {"fallback": true}}}
    ]);
    json["bufferViews"][0] = serde_json::json!({
        "buffer": 1, "byteOffset": 0, "byteLength": mesh.positions.len() * 12, "byteStride": 12,
        "extensions": {"EXT_meshopt_compression": {"buffer": 0, "byteOffset": packed_off,
            "byteLength": vpos.len(), "byteStride": 12, "count": mesh.positions.len(), "mode": "ATTRIBUTES"}}
    });
    json["bufferViews"][3] = serde_json::json!({
        "buffer": 1, "byteOffset": mesh.positions.len() * 12, "byteLength": mesh.indices.len() * 4,
        "extensions": {"EXT_meshopt_compression": {"buffer": 0, "byteOffset": packed_off + idx_off,
            "byteLength": vidx.len(), "byteStride": 4, "count": mesh.indices.len(), "mode": "TRIANGLES"}}
    });
    json["extensionsUsed"] = serde_json::json!(["EXT_meshopt_compression"]);
    json["extensionsRequired"] = serde_json::json!(["EXT_meshopt_compression"]);
    let got = inspect(
        &glb(&json, &all),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("meshopt file accepted");
    assert_eq!(got.mesh.triangle_count(), mesh.triangle_count());
    let (mean, _, _) = errors(&got.landmarks, &truth);
    assert!(mean < 0.2, "mean error {mean:.3} IOD");
    // A mode we do not decode is named with how to re-export.
    json["bufferViews"][3]["extensions"]["EXT_meshopt_compression"]["mode"] = "INDICES".into();
    let e = refusal(&glb(&json, &all)).to_string();
    assert!(
        e.contains("EXT_meshopt_compression") && e.contains("gltf-transform"),
        "{e}"
    );
}

#[test]
fn more_than_half_a_million_triangles_are_refused_before_they_are_read() {
    // The index accessor claims 1.8 M indices (600k triangles); the count alone refuses it.
    let mut j = triangle_json(None);
    j["accessors"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!(
            {"bufferView": 0, "componentType": 5125, "count": 1_800_000, "type": "SCALAR"}
        ));
    j["meshes"][0]["primitives"][0]["indices"] = 1.into();
    let e = refusal(&glb(&j, &tri_bin()));
    assert!(
        matches!(
            e,
            Refusal::TooManyTriangles {
                n: 600_000,
                limit: 500_000
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("simplify"), "{e}");
}

#[test]
fn vrm_1_metadata_is_read_too() {
    let (_, mesh, _) = cast::load_mesh("kofi").expect("cast");
    let (mut json, bin) = split(&export_glb(&mesh, "kofi"));
    json["extensionsUsed"] = serde_json::json!(["VRMC_vrm"]);
    json["extensions"] = serde_json::json!({"VRMC_vrm": {"specVersion": "1.0", "meta": {
        "name": "Kofi", "authors": ["A", "B"], "licenseUrl": "https://vrm.dev/licenses/1.0/",
        "commercialUsage": "personalNonProfit"
    }}});
    let got = inspect(
        &glb(&json, &bin),
        &Limits::default(),
        &Corrections::default(),
    )
    .expect("accepted");
    let vrm = got.report.vrm.expect("VRM meta");
    assert_eq!(
        (
            vrm.version.as_str(),
            vrm.title.as_str(),
            vrm.author.as_str()
        ),
        ("1.0", "Kofi", "A, B")
    );
    assert!(vrm.licence.contains("vrm.dev"));
    assert!(vrm.notes.iter().any(|n| n.contains("personalNonProfit")));
}

/// glTF's default material is white, so COLOR_0 with no material is the colour itself. The
/// intake multiplied it by the part's default colour, and every vertex-coloured head (the
/// whole human cast) came out darker and redder than its file: Rosa's white hair brown.
#[test]
fn vertex_colours_without_a_material_are_the_colours_themselves() {
    let (_, mesh, _) = cast::load_mesh("kofi").expect("cast");
    let glb = export_glb(&mesh, "kofi");
    let (json, _) = split(&glb);
    assert!(
        json.get("materials").is_none(),
        "the export writes no material"
    );
    let got = inspect(&glb, &Limits::default(), &Corrections::default()).expect("accepted");
    let mean = |c: &[glam::Vec3]| c.iter().copied().sum::<glam::Vec3>() / c.len() as f32;
    let (want, have) = (mean(&mesh.colors), mean(&got.mesh.colors));
    assert!(
        (want - have).abs().max_element() < 0.01 * want.max_element(),
        "mean colour {have} for the file's {want}"
    );
}
