//! `tts`, `render` and `bench movie`: greetings end to end.

use super::parse_expression;
use anyhow::bail;
use movie::Format;
use std::path::Path;
use studio::cast;

pub(super) fn tts(
    lang: &str,
    text: &str,
    speak: Option<&str>,
    id: &str,
    category: &str,
    out: &Path,
) -> anyhow::Result<()> {
    let m = studio::greeting::tts(text, speak, lang, id, category, out)?;
    println!(
        "wrote {} ({:.2} s, {} phonemes)",
        out.join("message.json").display(),
        m.duration,
        m.phonemes.as_ref().map_or(0, |p| p.phonemes.len())
    );
    Ok(())
}

pub(super) fn bench_movie(
    character: &str,
    message: &Path,
    format: Format,
    runs: usize,
    threads: Option<usize>,
) -> anyhow::Result<()> {
    use studio::greeting;
    let msg = greeting::load_message(message)?;
    let head = cast::load(character)?;
    let t = std::time::Instant::now();
    // Part of loading a character: its level of detail for this picture size.
    head.lod_for(format.profile().height);
    let setup = t.elapsed().as_secs_f64();
    let dir = std::env::temp_dir().join(format!("facegreet-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let out = dir.join(format!("bench.{}", format.extension()));
    let threads = threads.unwrap_or_else(studio::default_threads);
    let mut reps = Vec::new();
    for _ in 0..runs.max(1) {
        reps.push(greeting::render(
            &head,
            &msg,
            None,
            format,
            &out,
            threads,
            &|_, _| true,
        )?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    reps.sort_by_key(|r| r.wall);
    let best = reps[0];
    let median = reps[reps.len() / 2];
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let simd = movie::h264_uses_simd();
    println!(
    "{{\"format\":\"{format}\",\"character\":\"{character}\",\"seconds_of_video\":{:.3},\"frames\":{},\"bytes\":{},\"threads\":{threads},\"wall_s_best\":{:.4},\"wall_s_median\":{:.4},\"realtime_x\":{:.2},\"deform_ms\":{:.1},\"raster_ms\":{:.1},\"encode_ms\":{:.1},\"mux_ms\":{:.1},\"cpu_s_per_video_s\":{:.3},\"rig_setup_s\":{setup:.3},\"h264_simd\":{simd}}}",
    best.duration,
    best.frames,
    best.bytes,
    best.wall.as_secs_f64(),
    median.wall.as_secs_f64(),
    best.duration / best.wall.as_secs_f64(),
    ms(best.deform),
    ms(best.raster),
    ms(best.encode),
    ms(best.mux),
    (best.deform + best.raster + best.encode + best.mux).as_secs_f64() / best.duration,
);
    Ok(())
}

pub(super) fn render_cmd(
    character: &str,
    message: Option<&std::path::Path>,
    text: Option<(&str, &str)>,
    expression: Option<&str>,
    format: movie::Format,
    out: &std::path::Path,
    threads: usize,
) -> anyhow::Result<()> {
    use studio::greeting;
    let expression = match expression {
        Some(s) => {
            let spec = parse_expression(s)?;
            Some(tracks::ExpressionTrack::constant(
                spec.expression,
                spec.intensity,
            ))
        }
        None => None,
    };
    let tmpdir;
    let msg = match (message, text) {
        (Some(p), _) => greeting::load_message(p)?,
        (None, Some((t, l))) => {
            tmpdir = std::env::temp_dir().join(format!("facegreet-tts-{}", std::process::id()));
            greeting::tts(t, None, l, "cli", "", &tmpdir)?;
            let m = greeting::load_message(&tmpdir);
            let _ = std::fs::remove_dir_all(&tmpdir);
            m?
        }
        (None, None) => bail!("give --message FILE or --text T --lang L"),
    };
    let head = cast::load(character)?;
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(format!("{format}"));
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        true
    };
    let rep = greeting::render(&head, &msg, expression, format, out, threads, &progress)?;
    bar.finish_and_clear();
    let drawn = head.lod_for(format.profile().height).indices.len() / 3;
    println!(
        "wrote {} ({} bytes, {:.2} s, {} frames of {} triangles, {:.2} s wall: deform {:.0} ms, raster {:.0} ms, encode {:.0} ms, mux {:.0} ms)",
        out.display(),
        rep.bytes,
        rep.duration,
        rep.frames,
        drawn,
        rep.wall.as_secs_f64(),
        rep.deform.as_secs_f64() * 1e3,
        rep.raster.as_secs_f64() * 1e3,
        rep.encode.as_secs_f64() * 1e3,
        rep.mux.as_secs_f64() * 1e3,
    );
    Ok(())
}
