//! A performer's clip → a message directory (paper §8): `message.json` with the lip track,
//! `voice.wav` from the clip's sound, `overlay.mp4` (what the analysis saw, on the frames),
//! `tracks.png` and `tracks.csv`; with markers, `expressions.csv` (spec §6: each frame's
//! expression and the seven classes' probabilities). Everything is written into a staging directory beside the
//! destination and renamed into place at the end, so a failure leaves nothing half-made.

use crate::font::draw_text;
use anyhow::Context;
use facerig::recognition::{recognise_observed, Recognition};
use facerig::{Expression, MuscleWeights};
use movie::{Mp4Writer, VideoProfile, Voice};
use raster::Frame as Picture;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tracks::ExpressionTrack;
use tracks::{Life, Message, FORMAT_TAG, FORMAT_VERSION};
use vision::markers::{find_blobs, label, MarkerTracker, MARKERS};
use vision::overlay::{draw, Canvas};
use vision::series::LipSeries;
use vision::track::{LipTracker, Observation};
use vision::VideoReader;

/// What to make.
#[derive(Debug, Clone, Default)]
pub struct AnalyzeOptions {
    /// What is said, when known.
    pub text: Option<String>,
    /// Its language.
    pub lang: Option<String>,
    /// Message id (default: the output directory's name).
    pub id: Option<String>,
    /// Category slug.
    pub category: String,
    /// Draw and encode `overlay.mp4` (the slowest part; off for benchmarks).
    pub overlay: bool,
    /// Track 43 blue markers (paper §7) into an expression track of muscle weights.
    pub markers: bool,
}

/// Where the time went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Demux + H.264 decode.
    pub decode: Duration,
    /// Face finding + lip map + fit.
    pub track: Duration,
    /// AAC decode.
    pub voice: Duration,
    /// Drawing and encoding the overlay.
    pub overlay: Duration,
    /// Series, files.
    pub write: Duration,
}

/// The outcome, for the command line and the job queue.
#[derive(Debug, Clone)]
pub struct AnalyzeReport {
    /// The clip.
    pub info: vision::ClipInfo,
    /// The tracks.
    pub series: LipSeries,
    /// Stage times.
    pub times: StageTimes,
    /// The message written.
    pub message: Message,
    /// Markers found in the first frame (when asked for).
    pub markers: Option<usize>,
    /// With markers: the stretches of the clip recognised as one expression (spec §6).
    pub expressions: Vec<ExpressionSpan>,
}

/// A stretch of frames recognised as one of the six expressions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpressionSpan {
    /// The expression.
    pub expression: Expression,
    /// First frame, seconds.
    pub start: f64,
    /// Last frame, seconds.
    pub end: f64,
    /// Its highest probability over the stretch.
    pub peak: f64,
}

/// Frames a stretch must last (0.12 s at 25 fps): a frame or two of a passing label is the
/// blend between two expressions, not one of them.
pub const SPAN_FRAMES: usize = 3;
/// A frame counts towards a stretch when its label is this sure (spec §6.2's optional 0.5).
const SPAN_P: f64 = 0.5;

/// The stretches of one label (not neutral), each at least [`SPAN_FRAMES`] long.
pub fn expression_spans(frames: &[Recognition], fps: f64) -> Vec<ExpressionSpan> {
    // Each frame's label when it is sure and not neutral.
    let sure: Vec<Option<(Expression, f64)>> = frames
        .iter()
        .map(|r| {
            let p = r
                .scores
                .iter()
                .find(|s| s.expression == r.label)
                .map_or(0.0, |s| s.probability);
            (r.label != Expression::Neutral && p >= SPAN_P).then_some((r.label, p))
        })
        .collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < sure.len() {
        let Some((e, mut peak)) = sure[k] else {
            k += 1;
            continue;
        };
        let start = k;
        while let Some(&Some((x, p))) = sure.get(k + 1) {
            if x != e {
                break;
            }
            peak = peak.max(p);
            k += 1;
        }
        if k + 1 - start >= SPAN_FRAMES {
            out.push(ExpressionSpan {
                expression: e,
                start: start as f64 / fps,
                end: k as f64 / fps,
                peak,
            });
        }
        k += 1;
    }
    out
}

/// `expressions.csv`: per frame, the label and the seven probabilities in
/// [`Expression::ALL`] order.
fn expressions_csv(frames: &[Recognition], fps: f64) -> String {
    let mut s = String::from("frame,t,label");
    for e in Expression::ALL {
        s.push_str(&format!(",p_{}", e.name()));
    }
    s.push('\n');
    for (k, r) in frames.iter().enumerate() {
        s.push_str(&format!("{k},{:.3},{}", k as f64 / fps, r.label.name()));
        for c in &r.scores {
            s.push_str(&format!(",{:.4}", c.probability));
        }
        s.push('\n');
    }
    s
}

/// Marker colour (BT.601 full-range Cb, Cr) and tolerance: saturated blue.
const MARKER_CHROMA: (f64, f64) = (200.0, 110.0);
const MARKER_TAU: f64 = 45.0;

/// The marker side of an analysis, frame by frame.
struct MarkerPass {
    tracker: Option<MarkerTracker>,
    /// The reference head as the first frame sees it.
    camera: Option<vision::markers::Camera>,
    weights: Vec<MuscleWeights>,
    /// Each frame's expression (spec §6), judged on the control points the markers see.
    recognised: Vec<Recognition>,
    found: usize,
}

impl MarkerPass {
    fn push(&mut self, frame: &vision::Frame) -> anyhow::Result<()> {
        let reference = crate::markers::reference()?;
        match self.tracker.as_mut() {
            None => {
                let blobs = find_blobs(frame, MARKER_CHROMA, MARKER_TAU, 4);
                let labelled = label(&blobs, &reference.layout);
                self.found = labelled.iter().filter(|l| l.is_some()).count();
                if self.found < MARKERS {
                    anyhow::bail!(
                        "found {} of the {MARKERS} blue markers in the first frame ({} blue spots): \
                         the first frame must show every marker, face on, at rest",
                        self.found,
                        blobs.len()
                    );
                }
                let mut start = [(0.0, 0.0); MARKERS];
                for (s, l) in start.iter_mut().zip(&labelled) {
                    *s = l.unwrap_or_default();
                }
                self.tracker = Some(MarkerTracker::new(frame, &start));
                self.camera = Some(reference.model.camera(&start));
            }
            Some(t) => t.track(frame),
        }
        if let (Some(t), Some(c)) = (&self.tracker, &self.camera) {
            let w = reference.model.solve(&t.displacements(), c);
            self.recognised
                .push(recognise_observed(&w, &reference.model.unknowns));
            self.weights.push(w);
        }
        Ok(())
    }
}

/// The analysis without files: decode and track an opened clip. `progress(done, total)` is
/// called per frame and returns whether to go on (false: stop with
/// [`crate::greeting::Cancelled`]). `each` sees every frame with its observation (the overlay
/// and the markers hook in here).
fn track_clip<R: std::io::Read + std::io::Seek>(
    mut reader: VideoReader<R>,
    progress: &mut dyn FnMut(usize, usize) -> bool,
    each: &mut dyn FnMut(&vision::Frame, &Observation, &LipTracker) -> anyhow::Result<()>,
) -> anyhow::Result<(vision::ClipInfo, Vec<Observation>, StageTimes)> {
    let info = reader.info().clone();
    let mut tracker = LipTracker::new()?;
    let mut obs = Vec::with_capacity(info.frames);
    let mut times = StageTimes::default();
    loop {
        let t = Instant::now();
        let Some(frame) = reader.next() else { break };
        let frame = frame?;
        times.decode += t.elapsed();
        let t = Instant::now();
        let o = tracker.push(&frame);
        times.track += t.elapsed();
        each(&frame, &o, &tracker)?;
        obs.push(o);
        if !progress(obs.len(), info.frames) {
            return Err(crate::greeting::Cancelled.into());
        }
    }
    Ok((info, obs, times))
}

/// Analyse `video` into the message directory `out`.
pub fn analyze(
    video: &Path,
    out: &Path,
    opts: &AnalyzeOptions,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> anyhow::Result<AnalyzeReport> {
    let stage = staging_dir(out)?;
    let result = (|| {
        let open = || {
            File::open(video)
                .map(BufReader::new)
                .with_context(|| format!("cannot open {}", video.display()))
        };
        // One parse of the file's tables serves the pictures and the voice.
        let (reader, movie) = VideoReader::open(open()?)?;
        let clip_fps = reader.info().fps;
        let t = Instant::now();
        let voice = vision::audio::read_voice(&mut open()?, &movie)?;
        let voice_time = t.elapsed();
        let voice = voice.unwrap_or_else(|| Voice {
            samples: Vec::new(),
            rate: 44_100,
        });
        let mut writer: Option<Mp4Writer<BufWriter<File>>> = None;
        let mut markers = opts.markers.then(|| MarkerPass {
            tracker: None,
            camera: None,
            weights: Vec::new(),
            recognised: Vec::new(),
            found: 0,
        });
        let mut face = None;
        let mut overlay_time = Duration::ZERO;
        let (info, obs, mut times) = track_clip(reader, progress, &mut |frame, o, tr| {
            if let Some(m) = markers.as_mut() {
                m.push(frame)?;
            }
            if !opts.overlay {
                return Ok(());
            }
            let t = Instant::now();
            let (w, h) = (frame.width & !1, frame.height & !1);
            if writer.is_none() {
                let profile = VideoProfile {
                    width: w,
                    height: h,
                    fps: clip_fps.round().max(1.0) as u32,
                    video_bps: 1_500_000,
                    audio_bps: 96_000,
                };
                let file = BufWriter::new(File::create(stage.join("overlay.mp4"))?);
                writer = Some(Mp4Writer::new(file, profile, &voice, &stage)?);
            }
            if let Some(b) = o.face {
                face = Some((b.x, b.y, b.w, b.h));
            }
            let full = frame.rgba();
            let mut rgba = Vec::with_capacity(w * h * 4);
            for row in 0..h {
                rgba.extend_from_slice(&full[row * frame.width * 4..(row * frame.width + w) * 4]);
            }
            let mut c = Canvas {
                px: &mut rgba,
                w,
                h,
            };
            draw(&mut c, o, face, tr.map.as_ref());
            if let Some(t) = markers.as_ref().and_then(|m| m.tracker.as_ref()) {
                for (m, &p) in t.p.iter().enumerate() {
                    let col = if t.seen[m] {
                        [255, 255, 255]
                    } else {
                        [255, 60, 60]
                    };
                    c.cross(p, 4.0, col);
                }
            }
            if let Some(wr) = writer.as_mut() {
                wr.push(&rgba)?;
            }
            overlay_time += t.elapsed();
            Ok(())
        })?;
        times.voice = voice_time;
        let t = Instant::now();
        if let Some(wr) = writer.take() {
            wr.finish()?;
        }
        times.overlay = overlay_time + t.elapsed();
        let t = Instant::now();
        let series = LipSeries::from_observations(&obs, info.fps);
        let lips = series.lip_track();
        let expression = markers.as_ref().map(|m| ExpressionTrack::Muscles {
            fps: info.fps,
            frames: m.weights.clone(),
        });
        if lips.is_none() && expression.is_none() {
            anyhow::bail!("no mouth was found in any frame: is there a face, lit from the front?");
        }
        let id = opts.id.clone().unwrap_or_else(|| {
            out.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "analysed".into())
        });
        let duration = if voice.samples.is_empty() {
            info.duration
        } else {
            voice.duration().min(info.duration.max(voice.duration()))
        };
        let message = Message {
            format: FORMAT_TAG.into(),
            version: FORMAT_VERSION,
            id: id.clone(),
            category: opts.category.clone(),
            text: opts.text.clone().unwrap_or_default(),
            lang: opts.lang.clone().unwrap_or_else(|| "und".into()),
            speak: None,
            voice: "voice.wav".into(),
            duration: duration.min(tracks::MAX_DURATION),
            phonemes: None,
            lips,
            expression,
            life: Life {
                seed: id
                    .bytes()
                    .fold(1u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64)),
                ..Life::default()
            },
        };
        message.check_size()?;
        let pcm: Vec<i16> = voice
            .samples
            .iter()
            .map(|s| (s.clamp(-1.0, 1.0) * 32767.0) as i16)
            .collect();
        std::fs::write(
            stage.join("voice.wav"),
            movie::audio::wav_bytes(&pcm, voice.rate)?,
        )?;
        std::fs::write(
            stage.join("message.json"),
            serde_json::to_string_pretty(&message)?,
        )?;
        std::fs::write(stage.join("tracks.csv"), series.csv())?;
        let expressions = match &markers {
            Some(m) => {
                std::fs::write(
                    stage.join("expressions.csv"),
                    expressions_csv(&m.recognised, info.fps),
                )?;
                expression_spans(&m.recognised, info.fps)
            }
            None => Vec::new(),
        };
        let plot = plot_tracks(&series, &voice, &expressions);
        crate::png_io::write(&plot, &stage.join("tracks.png"))?;
        times.write = t.elapsed();
        Ok(AnalyzeReport {
            info,
            series,
            times,
            message,
            markers: markers.map(|m| m.found),
            expressions,
        })
    })();
    match result {
        Ok(r) => {
            publish(&stage, out)?;
            Ok(r)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&stage);
            Err(e)
        }
    }
}

/// A fresh staging directory beside `out`.
fn staging_dir(out: &Path) -> anyhow::Result<PathBuf> {
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)?;
    let name = out
        .file_name()
        .context("the output directory has no name")?
        .to_string_lossy()
        .into_owned();
    let stage = parent.join(format!(".{name}.tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir(&stage).with_context(|| format!("cannot create {}", stage.display()))?;
    Ok(stage)
}

/// Put the staging directory in place of `out` (an earlier analysis there is replaced).
fn publish(stage: &Path, out: &Path) -> anyhow::Result<()> {
    if out.exists() {
        let old = stage.with_extension("old");
        std::fs::rename(out, &old)?;
        std::fs::rename(stage, out)?;
        let _ = std::fs::remove_dir_all(&old);
    } else {
        std::fs::rename(stage, out)?;
    }
    Ok(())
}

/// `tracks.png`: mouth width and opening over time, each on its own scale, above the voice's
/// loudness, with the frames the analysis was unsure of shaded.
pub fn plot_tracks(s: &LipSeries, voice: &Voice, spans: &[ExpressionSpan]) -> Picture {
    // A band for the recognised expressions below the voice when there are any (markers).
    let strip = if spans.is_empty() { 0 } else { 44usize };
    let (w, h) = (960usize, 360usize + strip);
    let mut p = Picture {
        width: w,
        height: h,
        rgba: [250u8, 250, 247, 255].repeat(w * h),
    };
    let (left, right, top) = (56usize, 16usize, 34usize);
    let plot_w = w - left - right;
    let (lip_h, env_top, env_h) = (200usize, top + 220, 80usize);
    let n = s.rows.len().max(2);
    let x_of = |i: usize| left as f64 + i as f64 / (n - 1) as f64 * plot_w as f64;
    let set = |p: &mut Picture, x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
            let o = (y as usize * w + x as usize) * 4;
            p.rgba[o..o + 3].copy_from_slice(&c);
        }
    };
    // Doubtful frames.
    for (i, r) in s.rows.iter().enumerate() {
        if r.bridged {
            let x0 = x_of(i) as i64;
            for x in x0..x0 + (plot_w / n).max(1) as i64 + 1 {
                for y in top..top + lip_h {
                    set(&mut p, x, y as i64, [236, 226, 226]);
                }
            }
        }
    }
    // Two bands, each on its own scale (an opening is a fraction of a width, and on one axis
    // it was a flat line): width above, opening below.
    let band = (lip_h - 12) / 2;
    let (wid_top, open_top) = (top, top + band + 12);
    for x in left..w - right {
        set(&mut p, x as i64, (wid_top + band) as i64, [160, 160, 160]);
        set(&mut p, x as i64, (open_top + band) as i64, [160, 160, 160]);
        set(&mut p, x as i64, (env_top + env_h) as i64, [160, 160, 160]);
    }
    let top_of = |f: &dyn Fn(&vision::series::Row) -> f64| {
        s.rows.iter().map(f).fold(0.02f64, f64::max) * 1.1
    };
    let max_w = top_of(&|r| r.width);
    let max_o = top_of(&|r| r.opening);
    let y_w = |v: f64| (wid_top + band) as f64 - v / max_w * band as f64;
    let y_o = |v: f64| (open_top + band) as f64 - v / max_o * band as f64;
    let line = |p: &mut Picture, vals: &[f64], y: &dyn Fn(f64) -> f64, c: [u8; 3]| {
        for i in 1..vals.len() {
            let (x0, y0, x1, y1) = (x_of(i - 1), y(vals[i - 1]), x_of(i), y(vals[i]));
            let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
            for k in 0..=steps {
                let t = k as f64 / steps as f64;
                let (x, yy) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
                for d in 0..2 {
                    set(p, x.round() as i64, yy.round() as i64 + d, c);
                }
            }
        }
    };
    let opening: Vec<f64> = s.rows.iter().map(|r| r.opening).collect();
    let width: Vec<f64> = s.rows.iter().map(|r| r.width).collect();
    line(&mut p, &width, &y_w, [40, 110, 200]);
    line(&mut p, &opening, &y_o, [210, 60, 50]);
    let (blue, red) = ([40, 110, 200], [210, 60, 50]);
    draw_text(&mut p, 4, wid_top, &format!("{max_w:.2}"), 1, blue);
    draw_text(&mut p, 4, wid_top + band - 8, "0", 1, blue);
    draw_text(&mut p, 4, open_top, &format!("{max_o:.2}"), 1, red);
    draw_text(&mut p, 4, open_top + band - 8, "0", 1, red);
    // Voice loudness per frame (RMS), as bars.
    let env = voice.envelope(s.fps, s.rows.len());
    let peak = env.iter().copied().fold(1e-6f64, f64::max);
    for (i, e) in env.iter().enumerate() {
        let bar = (e / peak * env_h as f64) as usize;
        let (x0, x1) = (x_of(i) as i64, x_of(i + 1) as i64);
        for x in x0..x1.max(x0 + 1) {
            for y in 0..bar {
                set(&mut p, x, (env_top + env_h - y) as i64, [150, 150, 150]);
            }
        }
    }
    draw_text(&mut p, left, 8, "mouth opening", 2, [210, 60, 50]);
    draw_text(&mut p, left + 190, 8, "mouth width", 2, [40, 110, 200]);
    draw_text(&mut p, left + 360, 8, "(per face width)", 2, [90, 90, 90]);
    draw_text(
        &mut p,
        left,
        env_top - 16,
        "voice loudness",
        2,
        [90, 90, 90],
    );
    let secs = s.rows.last().map_or(0.0, |r| r.t);
    let label = format!("{secs:.1} s");
    draw_text(
        &mut p,
        w - right - 6 * 2 * label.len(),
        h - 18,
        &label,
        2,
        [90, 90, 90],
    );
    draw_text(&mut p, left, h - 18, "0 s", 2, [90, 90, 90]);
    if !spans.is_empty() {
        let y0 = env_top + env_h + 22;
        draw_text(
            &mut p,
            left,
            y0 - 12,
            "expressions recognised from the markers (spec 6)",
            1,
            [90, 90, 90],
        );
        for sp in spans {
            let c = expression_colour(sp.expression);
            let (i0, i1) = (
                (sp.start * s.fps).round() as usize,
                (sp.end * s.fps).round() as usize,
            );
            let (x0, x1) = (x_of(i0) as i64, x_of(i1 + 1).min((w - right) as f64) as i64);
            for x in x0..x1.max(x0 + 1) {
                for y in y0..y0 + 18 {
                    set(&mut p, x, y as i64, c);
                }
            }
            let name = sp.expression.to_string();
            // The name inside its stretch when it fits, else its initial.
            let fits = (x1 - x0) as usize > 6 * name.len() + 4;
            let text = if fits { name } else { name[..1].to_string() };
            draw_text(&mut p, x0 as usize + 2, y0 + 5, &text, 1, [255, 255, 255]);
        }
    }
    p
}

/// A colour per expression for the plots.
fn expression_colour(e: Expression) -> [u8; 3] {
    match e {
        Expression::Neutral => [150, 150, 150],
        Expression::Happiness => [230, 160, 30],
        Expression::Sadness => [70, 100, 170],
        Expression::Surprise => [150, 80, 180],
        Expression::Fear => [60, 140, 120],
        Expression::Anger => [200, 50, 40],
        Expression::Disgust => [110, 130, 40],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facerig::recognition::recognise;

    #[test]
    fn the_plot_shows_each_recognised_stretch_in_its_colour_where_it_is() {
        let rows = (0..50)
            .map(|k| vision::series::Row {
                frame: k,
                t: k as f64 / 25.0,
                opening: 0.05,
                width: 0.3,
                jaw: 0.0,
                confidence: 1.0,
                bridged: false,
                shape: None,
            })
            .collect();
        let s = LipSeries {
            rows,
            fps: 25.0,
            rest: None,
            rest_opening: 0.0,
        };
        let voice = Voice {
            samples: vec![0.0; 88_200],
            rate: 44_100,
        };
        let plain = plot_tracks(&s, &voice, &[]);
        let spans = [ExpressionSpan {
            expression: Expression::Anger,
            start: 1.0,
            end: 1.6,
            peak: 0.9,
        }];
        let p = plot_tracks(&s, &voice, &spans);
        assert!(p.height > plain.height, "a band is added");
        // The band's middle row: anger's colour from 1.0 s to 1.6 s, nothing before 0.9 s.
        let y = plain.height + 11;
        let px = |t: f64| {
            let x = (56.0 + t / (49.0 / 25.0) * (960.0 - 72.0)) as usize;
            let o = (y * p.width + x) * 4;
            [p.rgba[o], p.rgba[o + 1], p.rgba[o + 2]]
        };
        assert_eq!(px(1.3), expression_colour(Expression::Anger));
        assert_ne!(px(0.8), expression_colour(Expression::Anger));
        assert_ne!(px(1.8), expression_colour(Expression::Anger));
    }

    #[test]
    fn a_stretch_is_one_sure_label_held_for_three_frames() {
        let at = |e: Expression, k: f64| {
            let mut w = MuscleWeights::ZERO;
            w.add_scaled(&e.table().weights, k);
            recognise(&w)
        };
        let n = Expression::Neutral;
        let (h, a) = (Expression::Happiness, Expression::Anger);
        // Neutral, four frames of a smile, two of anger (too short), neutral, three of anger.
        let frames: Vec<Recognition> = [
            (n, 0.0),
            (h, 1.0),
            (h, 1.0),
            (h, 0.9),
            (h, 1.0),
            (a, 1.0),
            (a, 1.0),
            (n, 0.0),
            (a, 1.0),
            (a, 1.0),
            (a, 1.0),
        ]
        .iter()
        .map(|&(e, k)| at(e, k))
        .collect();
        let spans = expression_spans(&frames, 10.0);
        assert_eq!(spans.len(), 2, "{spans:?}");
        assert_eq!(spans[0].expression, h);
        assert!((spans[0].start - 0.1).abs() < 1e-9 && (spans[0].end - 0.4).abs() < 1e-9);
        assert_eq!(spans[1].expression, a);
        assert!((spans[1].start - 0.8).abs() < 1e-9 && (spans[1].end - 1.0).abs() < 1e-9);
        assert!(spans.iter().all(|s| s.peak >= SPAN_P && s.peak <= 1.0));
        let csv = expressions_csv(&frames, 10.0);
        assert!(csv.starts_with("frame,t,label,p_neutral,p_happiness,"));
        assert_eq!(csv.lines().count(), frames.len() + 1);
        assert!(csv
            .lines()
            .nth(2)
            .is_some_and(|l| l.starts_with("1,0.100,happiness,")));
    }
}
