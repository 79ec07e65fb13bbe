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

/// A landmark set as stored in `*.landmarks.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Landmarks {
    /// Free text: where the points came from.
    #[serde(default)]
    pub source: String,
    /// Name → model-space point.
    pub points: BTreeMap<String, [f64; 3]>,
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
    /// Parse from JSON and check completeness.
    pub fn from_json(s: &str) -> Result<Self, LandmarkError> {
        let l: Landmarks =
            serde_json::from_str(s).map_err(|e| LandmarkError::Parse(e.to_string()))?;
        l.check()?;
        Ok(l)
    }

    /// Serialise to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Every required name present, left points at larger x than right.
    pub fn check(&self) -> Result<(), LandmarkError> {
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

    /// A point by name (zero if absent; call [`Landmarks::check`] first).
    pub fn get(&self, name: &str) -> DVec3 {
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
