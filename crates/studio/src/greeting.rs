//! Greetings end to end: speech from text (eSpeak NG) into a message directory, and a message
//! rendered into a movie of a format. Frames are rendered in parallel, one head per worker, and
//! handed to the encoder in order through a bounded reorder window (no whole movie in memory).

use crate::cast::Head;
use crate::stage::{HeadMotion, Studio};
use anyhow::{bail, Context};
use movie::{Format, Voice};
use raster::Frame;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};
use tracks::{
    compose, ExpressionTrack, Life, Message, Performance, Phoneme, PhonemeTrack, FORMAT_TAG,
    FORMAT_VERSION,
};

/// Speaking rate for greetings (words per minute): a little slower than eSpeak's 175.
pub const WPM: u32 = 150;

/// The eSpeak voice for one of our language codes.
pub fn espeak_voice(lang: &str) -> &str {
    match lang {
        // Debian's Mandarin dictionary is small: we speak pinyin (the message's `speak`).
        "cmn" | "zh" | "zh-cmn" => "cmn-latn-pinyin",
        "yue" | "zh-yue" => "yue",
        other => other,
    }
}

/// Speak a text and write `message.json` + `voice.wav` into `dir`.
pub fn tts(
    text: &str,
    speak: Option<&str>,
    lang: &str,
    id: &str,
    category: &str,
    dir: &Path,
) -> anyhow::Result<Message> {
    let voice = Speaker {
        name: espeak_voice(lang),
        wpm: WPM,
        pitch: 50,
    };
    tts_with(text, speak, lang, voice, id, category, dir)
}

/// The eSpeak voice, rate and pitch of a message.
#[derive(Debug, Clone, Copy)]
pub struct Speaker<'a> {
    /// An eSpeak voice name or identifier (`en`, `gmw/en-US`, `yue`).
    pub name: &'a str,
    /// Words per minute (80–450).
    pub wpm: u32,
    /// 0–100 (eSpeak's default 50).
    pub pitch: u32,
}

/// [`tts`] with a chosen voice, rate and pitch.
pub fn tts_with(
    text: &str,
    speak: Option<&str>,
    lang: &str,
    voice: Speaker<'_>,
    id: &str,
    category: &str,
    dir: &Path,
) -> anyhow::Result<Message> {
    let said = speak.unwrap_or(text);
    let s = espeak::speak_with(said, voice.name, voice.wpm, voice.pitch)?;
    if s.samples.is_empty() {
        bail!("eSpeak produced no audio for `{said}`");
    }
    let duration = s.samples.len() as f64 / s.sample_rate as f64;
    let mut phonemes: Vec<Phoneme> = Vec::new();
    for (i, p) in s.phonemes.iter().enumerate() {
        let end = s
            .phonemes
            .get(i + 1)
            .map_or(duration, |n| n.start)
            .max(p.start);
        phonemes.push(Phoneme {
            start: p.start,
            end: end.min(duration),
            symbol: p.name.clone(),
        });
    }
    let msg = Message {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        id: id.into(),
        category: category.into(),
        text: text.into(),
        lang: lang.into(),
        speak: speak.map(str::to_string),
        voice: "voice.wav".into(),
        duration,
        phonemes: Some(PhonemeTrack {
            symbols: format!("espeak:{lang}"),
            phonemes,
        }),
        lips: None,
        expression: None,
        life: Life {
            seed: id
                .bytes()
                .fold(1u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64)),
            ..Life::default()
        },
    };
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    crate::atomic::write(
        &dir.join("voice.wav"),
        &movie::audio::wav_bytes(&s.samples, s.sample_rate)?,
    )?;
    crate::atomic::write(
        &dir.join("message.json"),
        serde_json::to_string_pretty(&msg)?.as_bytes(),
    )?;
    Ok(msg)
}

/// A message file and its voice, loaded.
pub struct LoadedMessage {
    /// The message.
    pub message: Message,
    /// Its voice.
    pub voice: Voice,
}

/// Load `message.json` (or a directory holding one) and its voice.
pub fn load_message(path: &Path) -> anyhow::Result<LoadedMessage> {
    let file: PathBuf = if path.is_dir() {
        path.join("message.json")
    } else {
        path.to_path_buf()
    };
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let message =
        Message::from_json(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let wav = file.parent().unwrap_or(Path::new(".")).join(&message.voice);
    let bytes =
        std::fs::read(&wav).with_context(|| format!("reading the voice {}", wav.display()))?;
    let voice = movie::read_wav(&bytes).with_context(|| format!("decoding {}", wav.display()))?;
    Ok(LoadedMessage { message, voice })
}

/// Per-stage times of one render (CPU time summed over workers for deform and raster).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RenderReport {
    /// Frames written.
    pub frames: usize,
    /// Seconds of movie.
    pub duration: f64,
    /// Bytes written.
    pub bytes: u64,
    /// Muscle deformation.
    pub deform: Duration,
    /// Rasterization.
    pub raster: Duration,
    /// Video (and audio) encoding.
    pub encode: Duration,
    /// Muxing.
    pub mux: Duration,
    /// Wall clock.
    pub wall: Duration,
}

/// Samples per pixel for every format (4× MSAA: these are what people see).
const SAMPLES: usize = 4;

/// Render frames `0..n` of a performance at `w`×`h`, `fps`, calling `sink` in frame order.
/// `threads` workers render ahead at most `2·threads` frames of the encoder.
#[allow(clippy::too_many_arguments)]
pub fn render_frames(
    head: &Head,
    perf: &Performance,
    w: usize,
    h: usize,
    fps: f64,
    n: usize,
    threads: usize,
    mut sink: impl FnMut(usize, &Frame) -> anyhow::Result<()>,
) -> anyhow::Result<(Duration, Duration)> {
    let threads = threads.clamp(1, 64);
    if threads == 1 {
        // One thread: render and hand over in turn on the caller's thread (the service's
        // blocking-pool threads persist; short-lived threads each cost a malloc arena).
        let mut st = Studio::new(head, w, h, SAMPLES, 1)?;
        let mut f = empty_frame();
        let mut times = (Duration::ZERO, Duration::ZERO);
        for i in 0..n {
            render_one(head, perf, &mut st, i as f64 / fps, &mut f, &mut times)?;
            sink(i, &f)?;
        }
        return Ok(times);
    }
    let window = 2 * threads;
    let state = Mutex::new((0usize, BTreeMap::<usize, Frame>::new(), false));
    let cv = Condvar::new();
    let times = Mutex::new((Duration::ZERO, Duration::ZERO));
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let spare: Mutex<Vec<Frame>> = Mutex::new(Vec::new());
    std::thread::scope(|sc| -> anyhow::Result<()> {
        for worker in 0..threads {
            let (state, cv, times, failure, spare) = (&state, &cv, &times, &failure, &spare);
            sc.spawn(move || {
                let res = (|| -> anyhow::Result<()> {
                    let mut st = Studio::new(head, w, h, SAMPLES, 1)?;
                    let mut dr = (Duration::ZERO, Duration::ZERO);
                    // Worker k draws frames k, k + threads, …: a renderer draws the triangles
                    // its last frame hid late, so exact depth ties may fall either way, and
                    // frames taken first come first served made the same greeting's bytes
                    // differ from run to run (Lin's phone movie, one run in four).
                    for i in (worker..n).step_by(threads) {
                        // Wait until the encoder is within the window of this frame.
                        {
                            let mut g = state.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
                            while i >= g.0 + window && !g.2 {
                                g = cv.wait(g).map_err(|_| anyhow::anyhow!("poisoned"))?;
                            }
                            if g.2 {
                                break;
                            }
                        }
                        // A frame the encoder is done with, or a new one (a fresh 1.2 MB buffer
                        // a frame cost page faults and zeroing).
                        let mut f = spare
                            .lock()
                            .ok()
                            .and_then(|mut v| v.pop())
                            .unwrap_or_else(empty_frame);
                        render_one(head, perf, &mut st, i as f64 / fps, &mut f, &mut dr)?;
                        let mut g = state.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
                        g.1.insert(i, f);
                        cv.notify_all();
                    }
                    if let Ok(mut t) = times.lock() {
                        t.0 += dr.0;
                        t.1 += dr.1;
                    }
                    Ok(())
                })();
                if let Err(e) = res {
                    if let Ok(mut f) = failure.lock() {
                        f.get_or_insert(e);
                    }
                    if let Ok(mut g) = state.lock() {
                        g.2 = true;
                    }
                    cv.notify_all();
                }
            });
        }
        // The encoder side: take frames in order.
        let mut done = 0;
        while done < n {
            let frame = {
                let mut g = state.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
                loop {
                    if let Some(f) = g.1.remove(&done) {
                        break Some(f);
                    }
                    if g.2 {
                        break None;
                    }
                    g = cv.wait(g).map_err(|_| anyhow::anyhow!("poisoned"))?;
                }
            };
            let Some(frame) = frame else { break };
            let r = sink(done, &frame);
            if let Ok(mut v) = spare.lock() {
                v.push(frame);
            }
            let mut g = state.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
            g.0 = done + 1;
            if r.is_err() {
                g.2 = true;
            }
            cv.notify_all();
            drop(g);
            r?;
            done += 1;
        }
        Ok(())
    })?;
    if let Some(e) = failure.lock().ok().and_then(|mut f| f.take()) {
        return Err(e);
    }
    let t = times.lock().map(|t| *t).unwrap_or_default();
    Ok(t)
}

fn empty_frame() -> Frame {
    Frame {
        width: 0,
        height: 0,
        rgba: Vec::new(),
    }
}

/// Pose and draw the performance at `t` into `f`; adds (deform, raster) time to `times`.
fn render_one(
    head: &Head,
    perf: &Performance,
    st: &mut Studio<'_>,
    t: f64,
    f: &mut Frame,
    times: &mut (Duration, Duration),
) -> anyhow::Result<()> {
    let drive = perf.at(t);
    let pose = compose(&drive, &head.rig.mouth, &head.rig.lip_gains);
    let t0 = Instant::now();
    st.pose(&pose);
    let t1 = Instant::now();
    let motion = HeadMotion {
        yaw: drive.head[0] as f32,
        pitch: drive.head[1] as f32,
        roll: drive.head[2] as f32,
    };
    st.draw(motion, f)?;
    times.0 += t1 - t0;
    times.1 += t1.elapsed();
    Ok(())
}

/// The caller's progress callback asked to stop (shutdown); nothing was written.
#[derive(Debug, thiserror::Error)]
#[error("render cancelled")]
pub struct Cancelled;

fn go_on(
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
    done: usize,
    total: usize,
) -> anyhow::Result<()> {
    if progress(done, total) {
        Ok(())
    } else {
        Err(Cancelled.into())
    }
}

/// Render a message as `format` into `out` (written atomically). `progress(done, total)`
/// returns whether to go on.
pub fn render(
    head: &Head,
    msg: &LoadedMessage,
    expression: Option<ExpressionTrack>,
    format: Format,
    out: &Path,
    threads: usize,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> anyhow::Result<RenderReport> {
    let start = Instant::now();
    let perf = Performance::new(&msg.message, expression)?;
    let p = format.profile();
    let fps = p.fps as f64;
    let mut rep = RenderReport {
        duration: perf.duration,
        ..RenderReport::default()
    };
    let tmp = crate::atomic::temp_path(out);
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let buf = std::io::BufWriter::new(file);
    let result = (|| -> anyhow::Result<()> {
        match format {
            Format::Pc | Format::Mobile => {
                let n = perf.frames(fps);
                // With one thread (the service's workers) the voice is encoded in line; with more
                // it overlaps the first frames on a thread of its own.
                let spool = tmp.parent().unwrap_or(Path::new("."));
                let mut w =
                    movie::Mp4Writer::with_audio_thread(buf, p, &msg.voice, threads > 1, spool)?;
                let (d, r) =
                    render_frames(head, &perf, p.width, p.height, fps, n, threads, |i, f| {
                        w.push(&f.rgba)?;
                        // Stop between frames when asked (shutdown, a lost lease).
                        go_on(progress, i + 1, n)
                    })?;
                let (s, mut file) = w.finish()?;
                std::io::Write::flush(&mut file)?;
                rep.frames = s.frames;
                (rep.deform, rep.raster, rep.encode, rep.mux) = (d, r, s.encode + s.audio, s.mux);
            }
            Format::Gif => {
                let n = perf.frames(fps);
                let mut g = movie::GifWriter::new(buf, p.width, p.height, p.fps)?;
                let mut enc = Duration::ZERO;
                let (d, r) =
                    render_frames(head, &perf, p.width, p.height, fps, n, threads, |i, f| {
                        let t = Instant::now();
                        g.push(&f.rgba)?;
                        enc += t.elapsed();
                        go_on(progress, i + 1, n)
                    })?;
                let mut w = g.finish()?;
                std::io::Write::flush(&mut w)?;
                rep.frames = n;
                (rep.deform, rep.raster, rep.encode) = (d, r, enc);
            }
            Format::Poster => {
                // A moment into the greeting: mid-word, eyes open.
                let t = perf.eyes_open_near((perf.duration * 0.35).min(1.2));
                let mut shot = None;
                // Two frames at a rate that puts the second at t.
                let rate = 1.0 / t.max(1e-3);
                let (d, r) = render_frames(head, &perf, p.width, p.height, rate, 2, 1, |i, f| {
                    if i == 1 {
                        shot = Some(f.clone());
                    }
                    Ok(())
                })?;
                let f = shot.context("no poster frame")?;
                let bytes = crate::png_io::encode(&f)?;
                let mut b = buf;
                std::io::Write::write_all(&mut b, &bytes)?;
                std::io::Write::flush(&mut b)?;
                rep.frames = 1;
                (rep.deform, rep.raster) = (d, r);
                go_on(progress, 1, 1)?;
            }
        }
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
    rep.bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    rep.wall = start.elapsed();
    Ok(rep)
}
