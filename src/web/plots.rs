//! Pictures of a message's tracks for the review page, drawn by us as SVG.

use crate::store::editorial::MessageAdminRow;

/// The phonemes (and their visemes) along time, and the expression timeline's intensity, as an
/// SVG drawn by us.
pub(super) fn message_svg(m: &MessageAdminRow) -> String {
    let Ok(file) = tracks::Message::from_json(&m.tracks) else {
        return String::new();
    };
    let (w, h) = (880.0, 210.0);
    let d = file.duration.max(0.1);
    let x = |t: f64| 40.0 + (w - 50.0) * t / d;
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut svg = format!(
        "<svg class=\"plot\" viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\" role=\"img\" aria-label=\"Phonemes, lip opening and expression over time\">\
         <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#fff\"/>\
         <text x=\"4\" y=\"34\" font-size=\"11\" fill=\"#5b6475\">sounds</text>\
         <text x=\"4\" y=\"72\" font-size=\"11\" fill=\"#5b6475\">lips</text>\
         <text x=\"4\" y=\"150\" font-size=\"11\" fill=\"#5b6475\">face</text>"
    );
    if let Some(p) = &file.phonemes {
        for (i, ph) in p.phonemes.iter().enumerate() {
            let (x0, x1) = (x(ph.start), x(ph.end));
            let silent = ph.symbol == "_" || ph.symbol.trim().is_empty();
            let fill = if silent {
                "#eef0f4"
            } else if i % 2 == 0 {
                "#d6336c"
            } else {
                "#4d6b9e"
            };
            svg.push_str(&format!(
                "<rect x=\"{x0:.1}\" y=\"18\" width=\"{:.1}\" height=\"24\" fill=\"{fill}\" opacity=\"0.85\"><title>{} {:.2}–{:.2} s</title></rect>",
                (x1 - x0).max(0.5),
                esc(&ph.symbol),
                ph.start,
                ph.end
            ));
            if x1 - x0 > 14.0 && !silent {
                svg.push_str(&format!(
                    "<text x=\"{:.1}\" y=\"35\" font-size=\"10\" fill=\"#fff\" text-anchor=\"middle\">{}</text>",
                    0.5 * (x0 + x1),
                    esc(&ph.symbol)
                ));
            }
        }
    }
    // The mouth's opening as the renderer will drive it (coarticulated visemes, or the lip
    // track measured from a clip): (h₁/h₁₀ + h₂/h₂₀)/2 − 1, so 0 is closed at rest and 1 is
    // twice the rest opening (the widest viseme, /a/).
    if let Ok(perf) = tracks::Performance::new(&file, None) {
        let y = |o: f64| 84.0 - 30.0 * o.clamp(0.0, 1.0);
        let mut path = String::new();
        let steps = (d / 0.02).ceil() as usize;
        for n in 0..=steps {
            let t = (n as f64 * 0.02).min(d);
            let p = perf.at(t).lips.0;
            let o = 0.5 * (p[1] + p[2]) - 1.0;
            path.push_str(&format!(
                "{}{:.1},{:.1} ",
                if n == 0 { "M" } else { "L" },
                x(t),
                y(o)
            ));
        }
        svg.push_str(&format!(
            "<line x1=\"40\" y1=\"84\" x2=\"{:.1}\" y2=\"84\" stroke=\"#e4e7ee\"/><path d=\"{path}\" fill=\"none\" stroke=\"#2f7d5b\" stroke-width=\"1.5\"><title>mouth opening</title></path>",
            x(d)
        ));
    }
    // The expression timeline: the strongest expression's intensity between keys.
    if let Some(tracks::ExpressionTrack::Keys { keys }) = &file.expression {
        let y = |i: f64| 190.0 - 85.0 * i;
        let mut path = String::new();
        for (n, k) in keys.iter().enumerate() {
            let i = k.mix.values().fold(0.0f64, |a, b| a.max(*b));
            path.push_str(&format!(
                "{}{:.1},{:.1} ",
                if n == 0 { "M" } else { "L" },
                x(k.t),
                y(i)
            ));
            let name = k
                .mix
                .iter()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map_or("neutral", |(e, _)| e.as_str());
            svg.push_str(&format!(
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"#d6336c\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#1d2330\">{}</text>",
                x(k.t),
                y(i),
                x(k.t) + 5.0,
                y(i) - 6.0,
                esc(name)
            ));
        }
        svg.push_str(&format!(
            "<path d=\"{path}\" fill=\"none\" stroke=\"#d6336c\" stroke-width=\"2\"/>"
        ));
    } else {
        svg.push_str("<text x=\"40\" y=\"160\" font-size=\"12\" fill=\"#5b6475\">no expression timeline: the face stays neutral (with blinks and small head motion)</text>");
    }
    // Seconds along the bottom.
    let mut t = 0.0;
    while t <= d + 1e-9 {
        svg.push_str(&format!(
            "<line x1=\"{0:.1}\" y1=\"50\" x2=\"{0:.1}\" y2=\"195\" stroke=\"#e4e7ee\"/><text x=\"{0:.1}\" y=\"206\" font-size=\"10\" fill=\"#5b6475\" text-anchor=\"middle\">{t:.0} s</text>",
            x(t)
        ));
        t += 1.0;
    }
    svg.push_str("</svg>");
    svg
}
