//! `analyze`: a performer's clip → a message directory, with a progress bar and stage times.

use std::path::Path;
use studio::analysis::{analyze as run, AnalyzeOptions};

pub(super) fn analyze(
    video: &Path,
    out: &Path,
    text: Option<String>,
    lang: Option<String>,
    category: String,
    overlay: bool,
    markers: bool,
) -> anyhow::Result<()> {
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("analysing [{bar:40}] {pos}/{len} frames {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let opts = AnalyzeOptions {
        text,
        lang,
        id: None,
        category,
        overlay,
        markers,
    };
    let report = run(video, out, &opts, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        true
    });
    bar.finish_and_clear();
    let r = report?;
    if let Some(n) = r.markers {
        println!("markers: {n} of 43 found in the first frame, tracked into the expression track");
        let spans: Vec<String> = r
            .expressions
            .iter()
            .map(|e| {
                format!(
                    "{} {:.2}–{:.2} s (P {:.2})",
                    e.expression.name(),
                    e.start,
                    e.end,
                    e.peak
                )
            })
            .collect();
        if spans.is_empty() {
            println!(
                "expressions: none held for {} frames",
                studio::analysis::SPAN_FRAMES
            );
        } else {
            println!("expressions: {}", spans.join(", "));
        }
    }
    let t = r.times;
    let total = t.decode + t.track + t.voice + t.overlay + t.write;
    println!(
        "wrote {}: {} frames ({}x{}, {:.2} fps, {:.1} s), {} bridged",
        out.display(),
        r.info.frames,
        r.info.width,
        r.info.height,
        r.info.fps,
        r.info.duration,
        r.series.bridged()
    );
    println!(
        "times: decode {:.0} ms, face+lips {:.0} ms, voice {:.0} ms, overlay {:.0} ms, files {:.0} ms ({:.0} frames/s without the overlay)",
        t.decode.as_secs_f64() * 1e3,
        t.track.as_secs_f64() * 1e3,
        t.voice.as_secs_f64() * 1e3,
        t.overlay.as_secs_f64() * 1e3,
        t.write.as_secs_f64() * 1e3,
        r.info.frames as f64 / (total - t.overlay).as_secs_f64().max(1e-9)
    );
    Ok(())
}
