//! The command line as a user meets it.

use std::path::PathBuf;
use std::process::Command;

fn facegreet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_facegreet"))
        .args(args)
        .output()
        .expect("run facegreet")
}

/// Run and require success, showing stderr if it failed.
fn facegreet_ok(args: &[&str]) -> std::process::Output {
    let out = facegreet(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn characters_lists_the_cast_with_triangle_counts() {
    let out = facegreet_ok(&["characters"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for id in ["ada", "kofi", "mei"] {
        let line = text
            .lines()
            .find(|l| l.starts_with(id))
            .unwrap_or_else(|| panic!("{id} missing:\n{text}"));
        let tris: usize = line.split('\t').nth(2).unwrap().parse().unwrap();
        assert!((8_000..=40_000).contains(&tris), "{line}");
    }
}

#[test]
fn an_unknown_expression_gets_an_error_listing_the_valid_names() {
    let out = facegreet(&[
        "still",
        "--character",
        "ada",
        "--expression",
        "joy",
        "--out",
        "/tmp/never.png",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    for n in [
        "neutral",
        "happiness",
        "sadness",
        "surprise",
        "fear",
        "anger",
        "disgust",
    ] {
        assert!(err.contains(n), "{err}");
    }
}

#[test]
fn an_unknown_character_names_the_available_ones() {
    let out = facegreet(&["still", "--character", "nobody", "--out", "/tmp/never.png"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("ada"));
}

#[test]
fn still_writes_a_png_of_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("k.png");
    facegreet_ok(&[
        "still",
        "--character",
        "kofi",
        "--expression",
        "happiness:0.7",
        "--size",
        "200x150",
        "--out",
        path.to_str().unwrap(),
    ]);
    let f = studio::png_io::read(&path).unwrap();
    assert_eq!((f.width, f.height), (200, 150));
    // The face is there: the centre differs from the corner background.
    let px = |x: usize, y: usize| &f.rgba[(y * 200 + x) * 4..(y * 200 + x) * 4 + 3];
    assert_ne!(px(100, 75), px(2, 2));
}

#[test]
fn export_writes_a_glb_that_loads_back_with_the_same_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mei.glb");
    facegreet_ok(&[
        "export",
        "--character",
        "mei",
        "--out",
        path.to_str().unwrap(),
    ]);
    let m = studio::gltf_io::import(&path, glam::Vec3::ONE).unwrap();
    let (_, orig, _) = studio::cast::load_mesh("mei").unwrap();
    assert_eq!(m.triangle_count(), orig.triangle_count());
    assert_eq!(m.positions, orig.positions);
}

#[test]
fn bench_render_prints_one_json_line() {
    let out = facegreet_ok(&[
        "bench",
        "render",
        "--character",
        "ada",
        "--size",
        "160x120",
        "--frames",
        "3",
        "--threads",
        "2",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"], 3);
    for k in ["seconds", "fps", "deform_ms", "raster_ms"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
}

#[test]
fn the_contact_sheet_of_the_scanned_head_renders_when_the_test_data_is_present() {
    if studio::cast::testdata_dir().is_none() {
        eprintln!("SKIPPED: ../shared/testdata/heads/LeePerrySmith.glb is not beside the checkout");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join("lee.png");
    facegreet_ok(&[
        "sheet",
        "--character",
        "lee",
        "--out",
        path.to_str().unwrap(),
    ]);
    let head = studio::cast::load("lee").unwrap();
    for (m, muscle) in head.rig.linear_muscles() {
        assert!(
            !muscle.zone.is_empty(),
            "{} has an empty zone on the scan",
            m.abbr()
        );
    }
}

#[test]
fn health_fails_clearly_when_nothing_listens() {
    let out = facegreet(&["health", "--url", "http://127.0.0.1:9/healthz"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("connecting to 127.0.0.1:9"), "{err}");
}
