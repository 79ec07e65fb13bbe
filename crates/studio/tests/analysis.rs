//! A performer's clip analysed into a message, and that message played on a character: the
//! character's mouth must open and close when the performer's did.

use std::path::PathBuf;
use studio::analysis::{analyze, AnalyzeOptions};
use studio::cast;
use tracks::Message;
use tracks::{compose, Performance};
use vision::series::{best_lagged_r, pearson};

fn clip(name: &str) -> Option<PathBuf> {
    studio::cast::test_clip(name)
}

#[test]
fn a_character_moves_its_lips_as_the_performer_did() {
    let Some(video) = clip("d20.mp4") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d20");
    let opts = AnalyzeOptions {
        overlay: false,
        ..Default::default()
    };
    let report = analyze(&video, &out, &opts, &mut |_, _| true).unwrap();
    for f in ["message.json", "voice.wav", "tracks.png", "tracks.csv"] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(!out.join("overlay.mp4").exists());
    let msg =
        Message::from_json(&std::fs::read_to_string(out.join("message.json")).unwrap()).unwrap();
    let performer: Vec<f64> = report.series.rows.iter().map(|r| r.opening).collect();
    let head = cast::load("ada").unwrap();
    let perf = Performance::new(&msg, None).unwrap();
    let fps = report.series.fps;
    let mut disp = Vec::new();
    let mut pos = Vec::new();
    let character: Vec<f64> = (0..performer.len())
        .map(|k| {
            let d = perf.at((k as f64 + 0.5) / fps);
            let pose = compose(&d, &head.rig.mouth, &head.rig.lip_gains);
            head.rig.deform(&pose, &mut disp, &mut pos);
            let s = facerig::lipgain::measure(&head.rig, &pos);
            s.h1 + s.upper_y(0.0)
        })
        .collect();
    let r = pearson(&character, &performer);
    let (rl, lag) = best_lagged_r(&character, &performer, 2);
    eprintln!("character opening vs performer's: r = {r:.3} (best {rl:.3} at lag {lag})");
    assert!(r >= 0.8, "r = {r:.3}");
}
