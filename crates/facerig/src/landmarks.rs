//! Named facial landmarks from which the rig places itself on any head (spec §4.3).

use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Landmarks every head must name (`_l`/`_r` = subject's left/right).
pub const REQUIRED: [&str; 32] = [
    "brow_inner_l",
    "brow_inner_r",
    "brow_mid_l",
    "brow_mid_r",
    "brow_outer_l",
    "brow_outer_r",
    "eye_inner_l",
    "eye_inner_r",
    "eye_outer_l",
    "eye_outer_r",
    "hairline",
    "nasion",
    "nose_tip",
    "alar_l",
    "alar_r",
    "zygion_l",
    "zygion_r",
    "mouth_corner_l",
    "mouth_corner_r",
    "upper_lip_top",
    "cupid_peak_l",
    "cupid_peak_r",
    "lower_lip_bottom",
    "chin",
    "menton",
    "jaw_angle_l",
    "jaw_angle_r",
    "temple_l",
    "temple_r",
    "mouth_line",
    "ear_l",
    "ear_r",
];

/// A complete landmark set as stored in `*.landmarks.json`. Parse, don't validate: the only
/// ways to make one ([`Landmarks::new`], [`Landmarks::from_json`], deserialising) check that
/// every [`REQUIRED`] name is there and sided correctly, so [`Landmarks::get`] of a required name
/// is always a real point, never a default zero.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawLandmarks")]
pub struct Landmarks {
    /// Free text: where the points came from.
    source: String,
    /// Name → model-space point.
    points: BTreeMap<String, [f64; 3]>,
}

/// The file's shape before it is checked.
#[derive(Deserialize)]
struct RawLandmarks {
    #[serde(default)]
    source: String,
    points: BTreeMap<String, [f64; 3]>,
}

impl TryFrom<RawLandmarks> for Landmarks {
    type Error = LandmarkError;
    fn try_from(r: RawLandmarks) -> Result<Self, LandmarkError> {
        Landmarks::new(r.source, r.points)
    }
}

/// Something is wrong with a landmark set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LandmarkError {
    /// Required names are absent.
    #[error("landmark set is missing {0:?}")]
    Missing(Vec<String>),
    /// The JSON did not parse.
    #[error("landmark file does not parse: {0}")]
    Parse(String),
    /// Left and right are swapped or collapsed.
    #[error("landmark `{0}` is not on the subject's left (+x) of the midline")]
    WrongSide(String),
}

impl Landmarks {
    /// A checked landmark set.
    pub fn new(
        source: impl Into<String>,
        points: BTreeMap<String, [f64; 3]>,
    ) -> Result<Self, LandmarkError> {
        let l = Landmarks {
            source: source.into(),
            points,
        };
        l.check()?;
        Ok(l)
    }

    /// Parse from JSON (and check, like every way of making one).
    pub fn from_json(s: &str) -> Result<Self, LandmarkError> {
        let raw: RawLandmarks =
            serde_json::from_str(s).map_err(|e| LandmarkError::Parse(e.to_string()))?;
        Landmarks::new(raw.source, raw.points)
    }

    /// Where the points came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Every named point.
    pub fn points(&self) -> &BTreeMap<String, [f64; 3]> {
        &self.points
    }

    /// Serialise to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Every required name present, left points at larger x than right.
    fn check(&self) -> Result<(), LandmarkError> {
        let missing: Vec<String> = REQUIRED
            .iter()
            .filter(|n| !self.points.contains_key(**n))
            .map(|s| s.to_string())
            .collect();
        if !missing.is_empty() {
            return Err(LandmarkError::Missing(missing));
        }
        for n in REQUIRED.iter().filter(|n| n.ends_with("_l")) {
            let r = format!("{}_r", &n[..n.len() - 2]);
            if self.get(n).x <= self.get(&r).x {
                return Err(LandmarkError::WrongSide(n.to_string()));
            }
        }
        Ok(())
    }

    /// A point by name. Every [`REQUIRED`] name is present by construction; asking for another
    /// name is a programming error (debug builds stop, release builds get the origin).
    pub fn get(&self, name: &str) -> DVec3 {
        debug_assert!(
            REQUIRED.contains(&name) || self.points.contains_key(name),
            "landmark `{name}` is neither required nor present"
        );
        self.points
            .get(name)
            .map(|p| DVec3::from(*p))
            .unwrap_or(DVec3::ZERO)
    }

    /// A sided point: `side` is "l" or "r".
    pub fn sided(&self, base: &str, side: &str) -> DVec3 {
        self.get(&format!("{base}_{side}"))
    }

    /// Midline x (mean of nasion and nose tip).
    pub fn midline_x(&self) -> f64 {
        0.5 * (self.get("nasion").x + self.get("nose_tip").x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn complete() -> BTreeMap<String, [f64; 3]> {
        REQUIRED
            .iter()
            .map(|n| {
                let x = if n.ends_with("_l") {
                    1.0
                } else if n.ends_with("_r") {
                    -1.0
                } else {
                    0.0
                };
                (n.to_string(), [x, 1.0, 2.0])
            })
            .collect()
    }

    #[test]
    fn a_landmark_set_with_a_missing_name_cannot_exist() {
        let mut p = complete();
        p.remove("nose_tip");
        assert_eq!(
            Landmarks::new("t", p.clone()),
            Err(LandmarkError::Missing(vec!["nose_tip".into()]))
        );
        let json = serde_json::json!({ "points": p }).to_string();
        assert!(matches!(
            Landmarks::from_json(&json),
            Err(LandmarkError::Missing(_))
        ));
        // Deserialising by any route checks too.
        assert!(serde_json::from_str::<Landmarks>(&json).is_err());
    }

    #[test]
    fn every_required_point_of_a_parsed_set_is_the_given_one_never_a_zero() {
        let l = Landmarks::new("t", complete()).unwrap();
        for n in REQUIRED {
            assert_ne!(l.get(n), DVec3::ZERO, "{n}");
        }
        let back: Landmarks = serde_json::from_str(&l.to_json()).unwrap();
        assert_eq!(back, l);
        let mut swapped = complete();
        swapped.insert("ear_l".into(), [-2.0, 0.0, 0.0]);
        assert_eq!(
            Landmarks::new("t", swapped),
            Err(LandmarkError::WrongSide("ear_l".into()))
        );
    }
}
