//! The `tts` job (issue 14): makes a draft message from a request, in a temp directory, from
//! one of three sources:
//! - text, spoken by eSpeak NG with the voice, rate and pitch the admin chose;
//! - a recorded voice: decoded, −16 LUFS, trimmed, with the text's phonemes aligned to it (or
//!   visemes from the sound alone without text);
//! - a performer's clip: the video analysis (lips from the mouth, voice from its audio), its
//!   overlay and plot kept for the review page.
//!
//! The files go into the media store and the message is recorded with the job's end under its
//! lease.

use super::{Jobs, Outcome};
use crate::store::editorial::{TtsDone, TtsRow};
use crate::store::JobRow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// What the work made, besides the directory's `voice.wav`.
struct Made {
    duration: f64,
    tracks: String,
    note: String,
    /// The clip's overlay and plot are in the directory.
    analysed: bool,
}

pub(super) async fn run(q: &Arc<Jobs>, job: &JobRow) -> anyhow::Result<Outcome> {
    let s = &q.store;
    let r = s
        .tts_of_job(job.id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("job {} speaks no request", job.id))?;
    let category = s
        .all_categories()
        .await?
        .into_iter()
        .find(|c| c.id == r.category_id)
        .ok_or_else(|| anyhow::anyhow!("category {} is gone", r.category_id))?;
    let out = q
        .cfg
        .tmp
        .join(crate::tempfiles::temp_name(&format!("tts-{}", r.id)));
    let upload = r.upload_key.as_deref().map(|k| s.media_path(k));
    let (dir, req, slug) = (out.clone(), r.clone(), category.slug.clone());
    let (result, lost) = q
        .supervise(
            job.id,
            |_| {},
            move |progress, cancel| make(&req, &slug, upload.as_deref(), &dir, progress, cancel),
        )
        .await;
    let made = match result {
        Ok(v) => v,
        Err(_) if lost => return Ok(Outcome::LostLease),
        Err(e) if e.downcast_ref::<studio::greeting::Cancelled>().is_some() && q.is_stopping() => {
            let _ = tokio::fs::remove_dir_all(&out).await;
            return Ok(Outcome::Interrupted);
        }
        Err(e) => {
            let _ = tokio::fs::remove_dir_all(&out).await;
            return Ok(Outcome::Failed(format!("{e:#}")));
        }
    };
    let voice_key = s.put_media_file(out.join("voice.wav"), "audio/wav").await?;
    let (overlay_key, plot_key) = if made.analysed {
        (
            Some(
                s.put_media_file(out.join("overlay.mp4"), "video/mp4")
                    .await?,
            ),
            Some(
                s.put_media_file(out.join("tracks.png"), "image/png")
                    .await?,
            ),
        )
    } else {
        (None, None)
    };
    let _ = tokio::fs::remove_dir_all(&out).await;
    let lang_name = espeak_name(&r.lang, &r.voice);
    let done = TtsDone {
        request: r.id,
        slug: category.slug,
        lang: (&r.lang, &lang_name),
        text: if r.text.trim().is_empty() {
            crate::store::editorial::NO_TEXT
        } else {
            &r.text
        },
        duration: made.duration,
        voice_key: &voice_key,
        tracks: &made.tracks,
        origin: &r.source,
        note: &made.note,
        overlay_key: overlay_key.as_deref(),
        plot_key: plot_key.as_deref(),
    };
    match s.finish_tts(job.id, &q.owner, &done).await? {
        Some(m) => {
            tracing::info!(message = m, source = %r.source, "message made");
            Ok(Outcome::Done)
        }
        None => Ok(Outcome::LostLease),
    }
}

/// The blocking part: a message directory in `dir` from the request's source.
fn make(
    req: &TtsRow,
    slug: &str,
    upload: Option<&Path>,
    dir: &Path,
    progress: &AtomicU64,
    cancel: &AtomicBool,
) -> anyhow::Result<Made> {
    let voice = studio::greeting::Speaker {
        name: &req.voice,
        wpm: req.rate as u32,
        pitch: req.pitch as u32,
    };
    let id = format!("{slug}-{}-{}", req.lang, req.id);
    let text = (!req.text.trim().is_empty()).then_some(req.text.as_str());
    let need = || upload.ok_or_else(|| anyhow::anyhow!("request {} has no uploaded file", req.id));
    let (m, note, analysed) = match req.source.as_str() {
        "voice" => {
            let path = need()?;
            let rec = studio::recorded::Recording {
                path,
                ext: Some(req.upload_ext.as_str()).filter(|e| !e.is_empty()),
                text,
                lang: &req.lang,
                speaker: voice,
            };
            let (m, report) = studio::recorded::message_from_recording(&rec, &id, slug, dir)?;
            let note = format!(
                "{} Recording: {} ({:.1} s as uploaded, {:.2} s of silence trimmed before and {:.2} s after); loudness {:.1} → {:.1} LUFS{}.",
                report.note,
                report.format,
                report.uploaded,
                report.trimmed.0,
                report.trimmed.1,
                report.loudness.0,
                report.loudness.1,
                if report.peak_limited { ", peaks limited to −1 dBFS" } else { "" },
            );
            (m, note, false)
        }
        "video" => {
            let path: PathBuf = need()?.to_path_buf();
            let opts = studio::analysis::AnalyzeOptions {
                text: text.map(str::to_string),
                lang: Some(req.lang.clone()),
                id: Some(id.clone()),
                category: slug.to_string(),
                overlay: true,
                markers: false,
            };
            let report = studio::analysis::analyze(&path, dir, &opts, &mut |done, total| {
                let p = 0.95 * done as f64 / total.max(1) as f64;
                progress.store(p.to_bits(), Ordering::Relaxed);
                !cancel.load(Ordering::SeqCst)
            })?;
            let loud = louder(&dir.join("voice.wav"))?;
            let note = format!(
                "Analysed from the performer's clip: {} frames at {:.1} fps, {}×{}; {} low-confidence frames bridged. The lips follow the mouth in the video; the voice is the clip's sound{loud}.",
                report.info.frames,
                report.info.fps,
                report.info.width,
                report.info.height,
                report.series.bridged(),
            );
            (report.message, note, true)
        }
        _ => {
            let m = studio::greeting::tts_with(&req.text, None, &req.lang, voice, &id, slug, dir)?;
            (m, String::new(), false)
        }
    };
    too_long(m.duration, &req.text, req.source.as_str())?;
    Ok(Made {
        duration: m.duration,
        tracks: serde_json::to_string_pretty(&m)?,
        note,
        analysed,
    })
}

/// A message over [`tracks::MAX_DURATION`] is refused here, in words, before it becomes a
/// draft that could be published (a 495-character text spoke for 61.65 s, a slow rate for
/// 148 s, and every greeting of them failed). Says how much to cut.
fn too_long(duration: f64, text: &str, source: &str) -> anyhow::Result<()> {
    let max = tracks::MAX_DURATION;
    if duration <= max {
        return Ok(());
    }
    let over = duration - max;
    let advice = if source == "text" || source.is_empty() {
        let chars = text.chars().count();
        // Speech is about even in time per character: cut the share that is over, and a
        // little more so the next try fits.
        let cut = ((chars as f64) * (1.0 - max / duration) * 1.05).ceil() as usize + 1;
        format!(
            "cut about {} of its {chars} characters, or choose a faster rate",
            cut.min(chars)
        )
    } else {
        format!("trim {over:.1} s or more from the recording")
    };
    anyhow::bail!(
        "It lasts {duration:.1} s spoken, and a message lasts at most {max:.0} s: {advice}."
    )
}

/// The clip's sound brought to −16 LUFS like a recorded voice (in place); what was done.
fn louder(wav: &Path) -> anyhow::Result<String> {
    let bytes = std::fs::read(wav)?;
    let mut v = movie::audio::read_wav(&bytes)?;
    match voice::normalise(&mut v.samples, v.rate) {
        Ok(l) => {
            let pcm: Vec<i16> = v
                .samples
                .iter()
                .map(|&s| (s.clamp(-1.0, 1.0) * 32767.0).round() as i16)
                .collect();
            studio::atomic::write(wav, &movie::audio::wav_bytes(&pcm, v.rate)?)?;
            Ok(format!(", loudness {:.1} → {:.1} LUFS", l.before, l.after))
        }
        Err(_) => Ok(" (silent)".into()),
    }
}

/// The display name of a language: eSpeak's name of its voice, else the code.
fn espeak_name(code: &str, voice: &str) -> String {
    espeak::voices()
        .ok()
        .and_then(|v| {
            v.into_iter()
                .find(|x| x.identifier == voice || x.code == code)
        })
        .map(|v| v.name)
        .unwrap_or_else(|| code.to_string())
}

#[cfg(test)]
mod tests {
    use super::too_long;

    #[test]
    fn a_message_over_a_minute_is_refused_with_how_much_to_cut() {
        assert!(too_long(59.9, "x", "text").is_ok());
        let e = too_long(61.65, &"a".repeat(495), "text")
            .unwrap_err()
            .to_string();
        assert!(e.contains("61.6 s") || e.contains("61.7 s"), "{e}");
        // 495 × (1 − 60/61.65) × 1.05 ≈ 13.9 → 15.
        assert!(e.contains("cut about 15 of its 495 characters"), "{e}");
        let e = too_long(148.0, "hello", "text").unwrap_err().to_string();
        assert!(e.contains("faster rate"), "{e}");
        let e = too_long(75.0, "", "voice").unwrap_err().to_string();
        assert!(e.contains("trim 15.0 s"), "{e}");
    }
}
