//! Video analysis figures (issue 13): accuracy of the markerless lip track against the
//! MediaPipe reference on both real clips, and speed end to end (demux + H.264 decode +
//! face + lips, no overlay) and of decoding alone. Run on one core to compare with
//! MediaPipe FaceMesh side by side: `bash bench/vision.sh`.
//!
//! `cargo bench -p facegreet-bench --bench vision` (set FACEGREET_TESTDATA if the clips are
//! not at ../shared/testdata).

use std::fs::File;
use std::io::BufReader;
use std::path::PathBuf;
use std::time::Instant;
use vision::series::{best_lagged_r, reference_track, LipSeries};
use vision::track::LipTracker;
use vision::VideoReader;

fn testdata() -> PathBuf {
    std::env::var_os("FACEGREET_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/testdata"))
}

fn reference(path: &std::path::Path) -> (Vec<f64>, Vec<f64>) {
    reference_track(&std::fs::read_to_string(path).expect("the reference CSV beside the clip"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    // CLIPS=d20 runs one clip only (bench/vision.sh interleaves runs with the peer's).
    let only = std::env::var("CLIPS").ok();
    for clip in ["d11", "d20"] {
        if only
            .as_deref()
            .is_some_and(|o| !o.split(',').any(|c| c == clip))
        {
            continue;
        }
        let video = testdata().join(format!("video/{clip}.mp4"));
        if !video.exists() {
            eprintln!("SKIPPED: {} is missing", video.display());
            continue;
        }
        let (mut decode, mut full) = (Vec::new(), Vec::new());
        let mut series = None;
        let mut frames = 0;
        for _ in 0..runs {
            let t = Instant::now();
            let (r, _) = VideoReader::open(BufReader::new(File::open(&video).unwrap())).unwrap();
            frames = 0;
            for f in r {
                f.unwrap();
                frames += 1;
            }
            decode.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let (r, _) = VideoReader::open(BufReader::new(File::open(&video).unwrap())).unwrap();
            let fps = r.info().fps;
            let mut tracker = LipTracker::new().unwrap();
            let obs: Vec<_> = r.map(|f| tracker.push(&f.unwrap())).collect();
            let s = LipSeries::from_observations(&obs, fps);
            full.push(t.elapsed().as_secs_f64());
            series = Some(s);
        }
        let s = series.unwrap();
        let (gap, width) = reference(&testdata().join(format!("video/{clip}.mediapipe.csv")));
        let ours_o: Vec<f64> = s.rows.iter().map(|r| r.opening).collect();
        let ours_w: Vec<f64> = s.rows.iter().map(|r| r.width).collect();
        let (ro, lo) = best_lagged_r(&ours_o, &gap, 2);
        let (rw, lw) = best_lagged_r(&ours_w, &width, 2);
        let bridged = s.bridged();
        println!(
            "{{\"clip\":\"{clip}\",\"frames\":{frames},\"decode_fps\":{:.0},\"analysis_fps\":{:.0},\"analysis_fps_best\":{:.0},\"opening_r\":{ro:.3},\"opening_lag\":{lo},\"width_r\":{rw:.3},\"width_lag\":{lw},\"bridged\":{bridged}}}",
            frames as f64 / median(decode),
            frames as f64 / median(full.clone()),
            frames as f64 / full.iter().cloned().fold(f64::INFINITY, f64::min),
        );
    }
}
