//! Visemes, phoneme→viseme tables and Cohen–Massaro coarticulation (spec §9).

use serde::{Deserialize, Serialize};

/// The MPEG-4-style set of 14 visemes plus silence (§9.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[allow(missing_docs)]
pub enum Viseme {
    Sil,
    PP,
    FF,
    TH,
    DD,
    Kk,
    CH,
    SS,
    Nn,
    RR,
    Aa,
    E,
    Ih,
    Oh,
    Ou,
}

/// Normalised lip targets p̂ = (w/w₀, h₁/h₁₀, h₂/h₂₀, x_off/x_off₀, δ−δ₀) (§9.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LipTarget(pub [f64; 5]);

impl LipTarget {
    /// The rest shape.
    pub const NEUTRAL: LipTarget = LipTarget([1.0, 1.0, 1.0, 1.0, 0.0]);
}

impl Viseme {
    /// All visemes.
    pub const ALL: [Viseme; 15] = [
        Viseme::Sil,
        Viseme::PP,
        Viseme::FF,
        Viseme::TH,
        Viseme::DD,
        Viseme::Kk,
        Viseme::CH,
        Viseme::SS,
        Viseme::Nn,
        Viseme::RR,
        Viseme::Aa,
        Viseme::E,
        Viseme::Ih,
        Viseme::Oh,
        Viseme::Ou,
    ];

    /// The viseme's conventional name (`sil`, `PP`, … `ou`).
    pub fn name(self) -> &'static str {
        match self {
            Viseme::Sil => "sil",
            Viseme::PP => "PP",
            Viseme::FF => "FF",
            Viseme::TH => "TH",
            Viseme::DD => "DD",
            Viseme::Kk => "kk",
            Viseme::CH => "CH",
            Viseme::SS => "SS",
            Viseme::Nn => "nn",
            Viseme::RR => "RR",
            Viseme::Aa => "aa",
            Viseme::E => "E",
            Viseme::Ih => "ih",
            Viseme::Oh => "oh",
            Viseme::Ou => "ou",
        }
    }

    /// Parse a viseme name.
    pub fn from_name(s: &str) -> Option<Viseme> {
        Viseme::ALL.into_iter().find(|v| v.name() == s)
    }

    /// Target p̂ (§9.2 table; placeholders to be fitted to data). Departure: the lingual
    /// consonants' h₁ (DD, TH, Kk, Nn, SS, CH, RR) is lowered to 1.05–1.15 from the spec's
    /// 1.15–1.40. With the spec's values a /t/ opened the mouth almost as far as /i/, and across
    /// the demo messages the opening did not follow the voice (r ≈ 0.25); the jaw is nearly
    /// closed for these consonants in real speech. PP's h₁ is 0.80 (spec 0.85) so that p, b
    /// and m reach the full lip seal (`Rig` seal, read off h₁ in `tracks::compose`).
    pub fn target(self) -> LipTarget {
        LipTarget(match self {
            Viseme::Sil => [1.00, 1.00, 1.00, 1.00, 0.0],
            Viseme::PP => [0.97, 0.80, 0.90, 1.00, 0.1],
            Viseme::FF => [1.00, 0.80, 1.10, 1.00, 0.2],
            Viseme::TH => [1.00, 1.10, 1.05, 1.00, 0.0],
            Viseme::DD => [1.00, 1.10, 1.05, 1.00, 0.0],
            Viseme::Kk => [1.00, 1.15, 1.05, 1.00, 0.0],
            Viseme::CH => [0.85, 1.15, 1.20, 0.90, 0.0],
            Viseme::SS => [1.05, 1.05, 1.05, 1.00, 0.0],
            Viseme::Nn => [1.00, 1.10, 1.05, 1.00, 0.0],
            Viseme::RR => [0.85, 1.15, 1.10, 0.90, 0.0],
            Viseme::Aa => [1.00, 2.00, 1.15, 1.00, -0.1],
            Viseme::E => [1.10, 1.60, 1.10, 1.00, 0.0],
            Viseme::Ih => [1.15, 1.30, 1.05, 1.00, 0.0],
            Viseme::Oh => [0.80, 1.80, 1.20, 0.90, -0.1],
            Viseme::Ou => [0.70, 1.30, 1.15, 0.80, 0.0],
        })
    }

    /// Dominance magnitude α (§9.2 defaults).
    pub fn dominance(self) -> f64 {
        match self {
            Viseme::PP | Viseme::FF => 3.0,
            Viseme::CH | Viseme::RR | Viseme::Ou => 1.5,
            Viseme::DD | Viseme::TH | Viseme::SS | Viseme::Nn => 0.6,
            Viseme::Kk => 0.5,
            _ => 1.0,
        }
    }
}

/// ARPAbet phoneme (stress digits ignored) → one or two visemes (diphthongs split 60/40).
pub fn arpabet(ph: &str) -> Option<&'static [Viseme]> {
    use Viseme::*;
    let p: String = ph
        .chars()
        .filter(|c| c.is_ascii_alphabetic())
        .collect::<String>()
        .to_ascii_uppercase();
    Some(match p.as_str() {
        "" | "SIL" | "SP" | "PAU" => &[Sil],
        "P" | "B" | "M" => &[PP],
        "F" | "V" => &[FF],
        "TH" | "DH" => &[TH],
        "T" | "D" => &[DD],
        "K" | "G" | "NG" => &[Kk],
        "CH" | "JH" | "SH" | "ZH" => &[CH],
        "S" | "Z" => &[SS],
        "N" | "L" => &[Nn],
        "R" | "ER" => &[RR],
        "AA" | "AH" | "HH" => &[Aa],
        "EH" | "AE" => &[E],
        "IH" | "IY" | "Y" => &[Ih],
        "AO" => &[Oh],
        "UW" | "UH" | "W" => &[Ou],
        "AY" => &[Aa, Ih],
        "AW" => &[Aa, Ou],
        "OY" => &[Oh, Ih],
        "EY" => &[E, Ih],
        "OW" => &[Oh, Ou],
        _ => return None,
    })
}

/// Cantonese Jyutping syllable (tone digit optional) → visemes: initial, then nucleus (§9.2).
pub fn jyutping(syllable: &str) -> Vec<Viseme> {
    use Viseme::*;
    let s: String = syllable
        .chars()
        .filter(|c| c.is_ascii_alphabetic())
        .collect::<String>()
        .to_ascii_lowercase();
    let initials: [(&str, Viseme); 19] = [
        ("gw", Ou),
        ("kw", Ou),
        ("ng", Kk),
        ("b", PP),
        ("p", PP),
        ("m", PP),
        ("f", FF),
        ("d", DD),
        ("t", DD),
        ("n", Nn),
        ("l", Nn),
        ("g", Kk),
        ("k", Kk),
        ("h", Kk),
        ("w", Ou),
        ("z", SS),
        ("c", SS),
        ("s", SS),
        ("j", Ih),
    ];
    let mut out = Vec::new();
    let mut rest = s.as_str();
    // A bare syllabic nasal (m, ng) is the whole syllable.
    if rest == "m" {
        return vec![PP];
    }
    if rest == "ng" {
        return vec![Kk];
    }
    for (ini, v) in initials {
        if let Some(r) = rest.strip_prefix(ini) {
            if !r.is_empty() {
                out.push(v);
                rest = r;
            }
            break;
        }
    }
    let nuclei: [(&str, Viseme); 8] = [
        ("aa", Aa),
        ("yu", Ou),
        ("oe", Oh),
        ("eo", Oh),
        ("a", Aa),
        ("e", E),
        ("i", Ih),
        ("o", Oh),
    ];
    let mut found = false;
    for (nuc, v) in nuclei {
        if rest.starts_with(nuc) {
            out.push(v);
            rest = &rest[nuc.len()..];
            found = true;
            break;
        }
    }
    if !found && rest.starts_with('u') {
        out.push(Ou);
        rest = &rest[1..];
    }
    // Glide or coda: i/u after the nucleus, or a final consonant.
    match rest {
        r if r.starts_with('i') || r.starts_with('y') => out.push(Ih),
        r if r.starts_with('u') => out.push(Ou),
        r if r.starts_with('m') || r.starts_with('p') => out.push(PP),
        r if r.starts_with("ng") || r.starts_with('k') => out.push(Kk),
        r if r.starts_with('n') || r.starts_with('t') => out.push(DD),
        _ => {}
    }
    if out.is_empty() {
        out.push(Sil);
    }
    out
}

/// A timed viseme segment (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisemeSegment {
    /// Start time.
    pub start: f64,
    /// End time.
    pub end: f64,
    /// Which viseme.
    pub viseme: Viseme,
}

/// Split a phoneme's time span among its visemes: 60/40 for two, equal otherwise.
pub fn split_segment(start: f64, end: f64, visemes: &[Viseme]) -> Vec<VisemeSegment> {
    match visemes.len() {
        0 => vec![],
        1 => vec![VisemeSegment {
            start,
            end,
            viseme: visemes[0],
        }],
        2 => {
            let mid = start + 0.6 * (end - start);
            vec![
                VisemeSegment {
                    start,
                    end: mid,
                    viseme: visemes[0],
                },
                VisemeSegment {
                    start: mid,
                    end,
                    viseme: visemes[1],
                },
            ]
        }
        n => (0..n)
            .map(|i| VisemeSegment {
                start: start + (end - start) * i as f64 / n as f64,
                end: start + (end - start) * (i + 1) as f64 / n as f64,
                viseme: visemes[i],
            })
            .collect(),
    }
}

/// Dominance-model parameters (§9.2 defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coarticulation {
    /// Exponent c.
    pub c: f64,
    /// Anticipatory rate θ_ant (s⁻¹).
    pub theta_ant: f64,
    /// Carry-over rate θ_car (s⁻¹).
    pub theta_car: f64,
    /// Time offset o_s (s); negative leads the sound.
    pub offset: f64,
    /// Window: segments within ±window of t count.
    pub window: f64,
}

/// Departure from §9.2's θ_ant = 10, θ_car = 12 s⁻¹: at those rates each segment's dominance
/// still weighs 37 % at 100 ms, so neighbouring phonemes smear together and the mouth stopped
/// following the voice (lip-sync r ≈ 0.3 on the demo messages); 25/28 s⁻¹ give r ≥ 0.5.
impl Default for Coarticulation {
    fn default() -> Self {
        Self {
            c: 1.0,
            theta_ant: 25.0,
            theta_car: 28.0,
            offset: 0.0,
            window: 0.5,
        }
    }
}

impl Coarticulation {
    /// D_s(t) for a segment centre (with offset) and magnitude α.
    pub fn dominance(&self, centre: f64, alpha: f64, t: f64) -> f64 {
        let tau = centre + self.offset - t;
        let theta = if tau >= 0.0 {
            self.theta_ant
        } else {
            self.theta_car
        };
        alpha * (-theta * tau.abs().powf(self.c)).exp()
    }

    /// p(t) = Σ D_s·T_s / Σ D_s for scalar targets (TV5 form).
    pub fn blend_scalar(&self, segs: &[(f64, f64, f64)], t: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for &(centre, alpha, target) in segs {
            if (centre - t).abs() > self.window {
                continue;
            }
            let d = self.dominance(centre, alpha, t);
            num += d * target;
            den += d;
        }
        if den > 0.0 {
            num / den
        } else {
            f64::NAN
        }
    }

    /// Blended lip target at time t, with the bilabial-closure rule (§9.2).
    pub fn lip_target(&self, segs: &[VisemeSegment], t: f64) -> LipTarget {
        let mut num = [0.0; 5];
        let mut den = 0.0;
        for s in segs {
            let centre = 0.5 * (s.start + s.end);
            if (centre - t).abs() > self.window {
                continue;
            }
            let d = self.dominance(centre, s.viseme.dominance(), t);
            let tg = s.viseme.target().0;
            for k in 0..5 {
                num[k] += d * tg[k];
            }
            den += d;
        }
        if den <= 0.0 {
            return LipTarget::NEUTRAL;
        }
        let mut p = num.map(|x| x / den);
        // Hard rule: lips closed during the middle 50 % of a PP segment.
        for s in segs {
            if s.viseme == Viseme::PP {
                let q = 0.25 * (s.end - s.start);
                if t >= s.start + q && t <= s.end - q {
                    let pp = Viseme::PP.target().0;
                    p[1] = p[1].min(pp[1]);
                    p[2] = p[2].min(pp[2]);
                }
            }
        }
        LipTarget(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tv5_cohen_massaro_blend() {
        let co = Coarticulation {
            c: 1.0,
            theta_ant: 12.0,
            theta_car: 12.0,
            offset: 0.0,
            window: 0.5,
        };
        let segs = [(0.10, 1.0, 0.0), (0.25, 1.0, 1.0), (0.40, 1.0, 0.2)];
        for (t, want) in [
            (0.1, 0.143183),
            (0.175, 0.477098),
            (0.25, 0.776388),
            (0.325, 0.554196),
            (0.4, 0.306299),
        ] {
            let got = co.blend_scalar(&segs, t);
            assert!((got - want).abs() < 1e-5, "p({t}) = {got}, expected {want}");
        }
    }

    #[test]
    fn cantonese_sei3_is_ss_e_ih() {
        assert_eq!(jyutping("sei3"), vec![Viseme::SS, Viseme::E, Viseme::Ih]);
        assert_eq!(jyutping("gwong2"), vec![Viseme::Ou, Viseme::Oh, Viseme::Kk]);
        assert_eq!(jyutping("m4"), vec![Viseme::PP]);
    }

    #[test]
    fn diphthongs_split_sixty_forty() {
        let v = arpabet("AY1").unwrap();
        let s = split_segment(0.0, 1.0, v);
        assert_eq!(s[0].viseme, Viseme::Aa);
        assert!((s[0].end - 0.6).abs() < 1e-12);
        assert_eq!(s[1].viseme, Viseme::Ih);
    }

    #[test]
    fn lips_stay_closed_in_the_middle_of_a_bilabial() {
        let co = Coarticulation::default();
        let segs = [
            VisemeSegment {
                start: 0.0,
                end: 0.1,
                viseme: Viseme::Aa,
            },
            VisemeSegment {
                start: 0.1,
                end: 0.2,
                viseme: Viseme::PP,
            },
            VisemeSegment {
                start: 0.2,
                end: 0.3,
                viseme: Viseme::Aa,
            },
        ];
        let p = co.lip_target(&segs, 0.15);
        assert!(p.0[1] <= 0.85 + 1e-12 && p.0[2] <= 0.90 + 1e-12, "{p:?}");
        let open = co.lip_target(&segs, 0.05);
        assert!(open.0[1] > 1.3, "{open:?}");
    }
}
