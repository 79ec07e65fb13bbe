//! Fitting an uploaded character (issue 11): the rig placed from its landmarks (with the
//! per-muscle and lip-gain calibration `Rig::build` does), the levels of detail built, and what
//! the approval page shows: the contact sheet of seven expressions, a portrait, the front and
//! side views with the landmarks, and a 3-second talking test movie. Each stage is timed.

use crate::cast::{self, Head};
use crate::greeting::{render, LoadedMessage};
use crate::intake::views::{Dot, Views};
use crate::intake::View;
use anyhow::Context;
use facerig::{FacePose, Landmarks, Mesh};
use glam::Vec3;
use std::path::Path;
use std::time::Instant;

/// The talking test (3.3 s): a short English line in our demo voice, compiled in so the fit needs
/// nothing at run time.
const TEST_MESSAGE: &str = include_str!("../../../assets/messages/birthday-en/message.json");
const TEST_VOICE: &[u8] = include_bytes!("../../../assets/messages/birthday-en/voice.wav");

/// What a fit made and how long each part took (seconds).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FitReport {
    /// Triangles of the full mesh.
    pub triangles: usize,
    /// Triangles drawn at each level (PC, phone).
    pub lod_triangles: [usize; 2],
    /// Rig placement and calibration.
    pub rig_seconds: f64,
    /// Levels of detail.
    pub lod_seconds: f64,
    /// Contact sheet, portrait and views.
    pub pictures_seconds: f64,
    /// The test movie.
    pub movie_seconds: f64,
}

/// Place the rig on a head and build its levels of detail (the fit proper).
pub fn place(id: &str, name: &str, mesh: Mesh, lm: Landmarks) -> anyhow::Result<(Head, FitReport)> {
    let t = Instant::now();
    let head = cast::from_mesh(id, name, mesh, lm)?;
    let rig_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let pc = head.lod_for(480).indices.len() / 3;
    let small = head.lod_for(240).indices.len() / 3;
    let report = FitReport {
        triangles: head.mesh.triangle_count(),
        lod_triangles: [pc, small],
        rig_seconds,
        lod_seconds: t.elapsed().as_secs_f64(),
        ..FitReport::default()
    };
    Ok((head, report))
}

/// What the placed rig says is off, for the approval page: the mouth ring off the lips (the
/// lip muscles would barely move them), and the speech rows whose calibration fell back to a
/// default. Each says what to look at.
pub fn rig_warnings(head: &Head) -> Vec<String> {
    let mut out = Vec::new();
    if let Err(e) = head.rig.sphincter_verdict() {
        out.push(format!(
            "The mouth ring is not on the lips ({e}): speech and the lip expressions will \
             barely move them. Check the mouth corners and the lip landmarks."
        ));
    }
    for row in facerig::lipmap::LipGains::SPEECH_ROWS {
        if head.rig.lip_gains.uncalibrated.iter().any(|r| r == row) {
            out.push(format!(
                "The lips' `{row}` row did not calibrate and uses a default: the mouth may \
                 move too little or too much in speech. Check the lip landmarks."
            ));
        }
    }
    out
}

/// The landmarks as dots (placed ones marked).
pub fn dots(lm: &Landmarks, confidence: &dyn Fn(&str) -> f32, placed: &[String]) -> Vec<Dot> {
    lm.points()
        .iter()
        .map(|(n, p)| Dot {
            name: n.clone(),
            point: Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
            confidence: confidence(n),
            placed: placed.iter().any(|x| x == n),
        })
        .collect()
}

/// The approval pictures into `out`: `sheet.png` (seven expressions), `poster.png` (neutral
/// portrait, 320×240), `front.png` and `side.png` (the views with the dots).
pub fn pictures(head: &Head, dots: &[Dot], out: &Path) -> anyhow::Result<f64> {
    let t = Instant::now();
    let sheet = crate::contact_sheet(head, 320, 300)?;
    crate::png_io::write(&sheet, &out.join("sheet.png"))?;
    let mut st = crate::Studio::new(head, 320, 240, 4, crate::default_threads())?;
    let poster = st.still(&FacePose::default(), crate::HeadMotion::default())?;
    crate::png_io::write(&poster, &out.join("poster.png"))?;
    let views = Views::new(&head.mesh).context("the head has no surface to view")?;
    crate::png_io::write(&views.picture(View::Front, dots), &out.join("front.png"))?;
    crate::png_io::write(&views.picture(View::Left, dots), &out.join("side.png"))?;
    Ok(t.elapsed().as_secs_f64())
}

/// The 3-second talking test into `out/talk.mp4` (PC format).
pub fn test_movie(
    head: &Head,
    out: &Path,
    threads: usize,
    progress: &(dyn Fn(usize, usize) -> bool + Sync),
) -> anyhow::Result<f64> {
    let t = Instant::now();
    let message = tracks::Message::from_json(TEST_MESSAGE).map_err(|e| anyhow::anyhow!("{e}"))?;
    let voice = movie::read_wav(TEST_VOICE).context("the test voice")?;
    let msg = LoadedMessage { message, voice };
    render(
        head,
        &msg,
        None,
        movie::Format::Pc,
        &out.join("talk.mp4"),
        threads,
        progress,
    )?;
    Ok(t.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_heads_fit_without_rig_warnings() {
        for (id, _) in cast::list() {
            let head = cast::load(&id).unwrap();
            assert_eq!(rig_warnings(&head), Vec::<String>::new(), "{id}");
        }
    }
}
