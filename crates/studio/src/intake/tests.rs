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
    let truth = Landmarks::from_json(cast::SCAN_LANDMARKS).expect("hand landmarks");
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

#[test]
fn draco_and_webp_are_named_with_how_to_re_export() {
    let Some(bytes) = head("nemetona.glb") else {
        return;
    };
    let e = inspect(&bytes, &Limits::default(), &Corrections::default())
        .err()
        .expect("refused");
    let msg = e.to_string();
    assert!(msg.contains("KHR_draco_mesh_compression"), "{msg}");
    assert!(msg.contains("gltf-transform"), "{msg}");
}

/// A GLB from JSON and a binary chunk.
fn glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(json).unwrap();
    while js.len() % 4 != 0 {
        js.push(b' ');
    }
    let mut bin = bin.to_vec();
    while bin.len() % 4 != 0 {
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
