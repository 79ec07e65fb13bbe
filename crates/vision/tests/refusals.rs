//! Every clip the analysis refuses, made here (ffmpeg writes the odd ones), with the reason
//! a person reads. Nothing is decoded from a refused file.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::Command;
use vision::{VideoReader, VisionError};

fn ffmpeg(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y"])
        .args(args)
        .arg(&out)
        .status()
        .expect("ffmpeg is installed (.ci/run installs it)");
    assert!(st.success(), "ffmpeg {args:?}");
    out
}

/// An H.264 clip (yuv420p) of an ffmpeg test source, with `extra` output options.
fn h264(dir: &Path, name: &str, source: &str, extra: &[&str]) -> PathBuf {
    let mut args = vec![
        "-f", "lavfi", "-i", source, "-c:v", "libx264", "-pix_fmt", "yuv420p",
    ];
    args.extend_from_slice(extra);
    ffmpeg(dir, name, &args)
}

fn open(p: &Path) -> Result<(), VisionError> {
    VideoReader::open(BufReader::new(File::open(p).unwrap())).map(|_| ())
}

fn refused(p: &Path) -> String {
    match open(p) {
        Ok(()) => panic!("{} was accepted", p.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn not_an_mp4_and_an_empty_file_are_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("photo.mp4");
    std::fs::write(
        &png,
        b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10\0\0\0\x10\x08\x02\0\0\0",
    )
    .unwrap();
    assert!(refused(&png).contains("not an MP4"), "{}", refused(&png));
    let empty = dir.path().join("empty.mp4");
    std::fs::write(&empty, b"").unwrap();
    assert!(
        refused(&empty).contains("not an MP4"),
        "{}",
        refused(&empty)
    );
}

#[test]
fn sound_only_has_no_video_track() {
    let dir = tempfile::tempdir().unwrap();
    let m4a = ffmpeg(
        dir.path(),
        "voice.mp4",
        &["-f", "lavfi", "-i", "sine=f=440:d=1", "-c:a", "aac"],
    );
    assert!(
        refused(&m4a).contains("no video track"),
        "{}",
        refused(&m4a)
    );
}

#[test]
fn other_codecs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let src = ["-f", "lavfi", "-i", "testsrc=size=64x64:rate=5:duration=1"];
    for (codec, name) in [
        ("libx265", "HEVC"),
        ("mpeg4", "MPEG-4 Part 2"),
        ("libaom-av1", "AV1"),
    ] {
        let mut args: Vec<&str> = src.to_vec();
        args.extend(["-c:v", codec, "-pix_fmt", "yuv420p"]);
        if codec == "libaom-av1" {
            args.extend(["-cpu-used", "8"]);
        }
        let clip = ffmpeg(dir.path(), &format!("{codec}.mp4"), &args);
        let why = refused(&clip);
        assert!(
            why.contains(name) && why.contains("only H.264"),
            "{codec}: {why}"
        );
    }
}

#[test]
fn longer_than_a_minute_or_larger_than_1080p_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let long = h264(
        dir.path(),
        "long.mp4",
        "color=c=gray:size=32x32:rate=2:duration=61",
        &[],
    );
    let why = refused(&long);
    assert!(
        why.contains("61.0 s") && why.contains("at most 60 s"),
        "{why}"
    );
    let big = h264(
        dir.path(),
        "big.mp4",
        "color=c=gray:size=2560x1440:rate=1:duration=1",
        &[],
    );
    let why = refused(&big);
    assert!(
        why.contains("2560×1440") && why.contains("1920×1080"),
        "{why}"
    );
}

#[test]
fn a_truncated_file_is_refused_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    // moov first (faststart), then cut inside mdat: the sample table points past the end.
    let clip = h264(
        dir.path(),
        "whole.mp4",
        "testsrc=size=128x128:rate=10:duration=2",
        &["-movflags", "+faststart"],
    );
    assert!(open(&clip).is_ok());
    let bytes = std::fs::read(&clip).unwrap();
    let cut = dir.path().join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let why = refused(&cut);
    assert!(why.contains("truncated"), "{why}");
    // moov last (a recording that never finished): no movie header at all.
    let late = h264(
        dir.path(),
        "late.mp4",
        "testsrc=size=128x128:rate=10:duration=2",
        &[],
    );
    let bytes = std::fs::read(&late).unwrap();
    let head = dir.path().join("unfinished.mp4");
    std::fs::write(&head, &bytes[..bytes.len() / 2]).unwrap();
    let why = refused(&head);
    assert!(why.contains("truncated") && why.contains("moov"), "{why}");
}

#[test]
fn a_small_h264_clip_decodes_whole() {
    let dir = tempfile::tempdir().unwrap();
    let clip = h264(
        dir.path(),
        "ok.mp4",
        "testsrc=size=96x64:rate=10:duration=1",
        &["-bf", "2"],
    );
    let (r, _) = VideoReader::open(BufReader::new(File::open(&clip).unwrap())).unwrap();
    let frames: Vec<_> = r.map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), 10);
    assert_eq!((frames[0].width, frames[0].height), (96, 64));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
    /// The demuxer never panics, whatever bytes it is given: random damage to a real clip's
    /// header (sizes, counts, offsets) gives an error or a movie, never a crash or a huge
    /// allocation.
    #[test]
    fn damaged_headers_never_panic(edits in proptest::collection::vec((0usize..4096, proptest::num::u8::ANY), 1..24)) {
        let bytes = sample_clip();
        let mut b = bytes.clone();
        for (at, v) in edits {
            let i = at % b.len().min(4096);
            b[i] = v;
        }
        let _ = vision::mp4::Movie::read(&mut std::io::Cursor::new(b));
    }
}

/// A small faststart clip (moov at the front, so header damage lands in the tables).
fn sample_clip() -> Vec<u8> {
    static CLIP: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    CLIP.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let p = ffmpeg(
            dir.path(),
            "s.mp4",
            &[
                "-f",
                "lavfi",
                "-i",
                "testsrc=size=64x64:rate=10:duration=1",
                "-f",
                "lavfi",
                "-i",
                "sine=d=1",
                "-c:v",
                "libx264",
                "-pix_fmt",
                "yuv420p",
                "-c:a",
                "aac",
                "-movflags",
                "+faststart",
                "-shortest",
            ],
        );
        std::fs::read(p).unwrap()
    })
    .clone()
}
