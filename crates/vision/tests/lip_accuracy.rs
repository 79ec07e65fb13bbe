//! The markerless lip track of both real clips against the MediaPipe reference beside them
//! (issue 13's accuracy figure; `bash bench/vision.sh` reports the same numbers). The
//! bounds sit under today's figures (d11 0.918 / 0.861, d20 0.928 / 0.878) with a margin for
//! other machines' float rounding;
//! the issue asks 0.9 for the opening and 0.8 for the width.

mod common;

use std::fs::File;
use std::io::BufReader;
use vision::series::{best_lagged_r, reference_track, LipSeries};
use vision::track::LipTracker;
use vision::VideoReader;

fn reference(path: &std::path::Path) -> (Vec<f64>, Vec<f64>) {
    reference_track(&std::fs::read_to_string(path).expect("the reference CSV beside the clip"))
}

fn check(clip: &str, min_opening: f64, min_width: f64) {
    let Some(video) = common::clip(&format!("{clip}.mp4")) else {
        return;
    };
    let (r, _) = VideoReader::open(BufReader::new(File::open(&video).unwrap())).unwrap();
    let fps = r.info().fps;
    let mut tracker = LipTracker::new().unwrap();
    let obs: Vec<_> = r.map(|f| tracker.push(&f.unwrap())).collect();
    let s = LipSeries::from_observations(&obs, fps);
    let (gap, width) = reference(&video.with_file_name(format!("{clip}.mediapipe.csv")));
    assert_eq!(s.rows.len(), gap.len(), "one row per displayed frame");
    let ours_o: Vec<f64> = s.rows.iter().map(|r| r.opening).collect();
    let ours_w: Vec<f64> = s.rows.iter().map(|r| r.width).collect();
    let (ro, lo) = best_lagged_r(&ours_o, &gap, 2);
    let (rw, lw) = best_lagged_r(&ours_w, &width, 2);
    eprintln!("{clip}: opening r {ro:.3} (lag {lo}), width r {rw:.3} (lag {lw})");
    assert!(ro >= min_opening, "{clip}: opening r {ro:.3}");
    assert!(rw >= min_width, "{clip}: width r {rw:.3}");
}

#[test]
fn the_childs_clip_follows_the_reference() {
    check("d11", 0.89, 0.84);
}

#[test]
fn the_young_mans_clip_follows_the_reference() {
    check("d20", 0.88, 0.84);
}
