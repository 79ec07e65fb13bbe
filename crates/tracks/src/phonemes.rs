//! Phoneme tracks, and eSpeak NG mnemonics → visemes for every language.

use crate::TrackError;
use facerig::viseme::{split_segment, Viseme, VisemeSegment};
use serde::{Deserialize, Serialize};

/// One timed phoneme (seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Phoneme {
    /// Start.
    pub start: f64,
    /// End.
    pub end: f64,
    /// Symbol in the track's set.
    pub symbol: String,
}

/// Time-stamped phonemes in a named symbol set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhonemeTrack {
    /// `espeak:<lang>` (eSpeak NG mnemonics), `arpabet`, `jyutping` or `viseme`.
    pub symbols: String,
    /// In time order.
    pub phonemes: Vec<Phoneme>,
}

impl PhonemeTrack {
    /// Viseme segments for coarticulation (§9.2).
    pub fn visemes(&self) -> Result<Vec<VisemeSegment>, TrackError> {
        let mut out = Vec::new();
        let mut last = 0.0f64;
        for p in &self.phonemes {
            if !(p.start >= 0.0 && p.end >= p.start && p.start + 1e-9 >= last) {
                return Err(TrackError::Timing(format!(
                    "phoneme `{}` at {:.3}–{:.3} s is out of order",
                    p.symbol, p.start, p.end
                )));
            }
            last = p.start;
            let v: Vec<Viseme> = match self.symbols.as_str() {
                s if s.starts_with("espeak") => espeak_visemes(&p.symbol),
                "arpabet" => facerig::viseme::arpabet(&p.symbol)
                    .map(|v| v.to_vec())
                    .ok_or_else(|| TrackError::Symbol {
                        set: self.symbols.clone(),
                        symbol: p.symbol.clone(),
                    })?,
                "jyutping" => facerig::viseme::jyutping(&p.symbol),
                "viseme" => {
                    vec![
                        Viseme::from_name(&p.symbol).ok_or_else(|| TrackError::Symbol {
                            set: self.symbols.clone(),
                            symbol: p.symbol.clone(),
                        })?,
                    ]
                }
                other => return Err(TrackError::SymbolSet(other.into())),
            };
            out.extend(split_segment(p.start, p.end, &v));
        }
        Ok(out)
    }
}

/// eSpeak NG phoneme mnemonic → visemes, for every language. Stress (`'`, `,`), length (`:`)
/// and tone digits are dropped; known mnemonics (English, Spanish, French, German, Mandarin
/// pinyin, Cantonese finals) are looked up; anything else falls back to the generic rule: each
/// vowel letter gives its vowel viseme and a leading consonant its place of articulation.
pub fn espeak_visemes(name: &str) -> Vec<Viseme> {
    use Viseme::*;
    let marks: String = name
        .chars()
        .filter(|c| !matches!(c, '\'' | ',' | ':' | ';' | '^' | '!' | '#' | '-'))
        .collect();
    // Tone digits go, but `0` (the vowel of "lot") and `3` (of "bird") are phonemes.
    let core: String = if marks == "0" || marks == "3" {
        marks
    } else {
        marks
            .trim_end_matches(|c: char| c.is_ascii_digit())
            .to_string()
    };
    if core.is_empty() || core.starts_with('_') || core == "|" {
        return vec![Sil];
    }
    let table: &[(&str, &[Viseme])] = &[
        // Consonants.
        ("p", &[PP]),
        ("b", &[PP]),
        ("m", &[PP]),
        ("ph", &[PP]),
        ("f", &[FF]),
        ("v", &[FF]),
        ("pf", &[PP, FF]),
        ("T", &[TH]),
        ("D", &[TH]),
        ("t", &[DD]),
        ("d", &[DD]),
        ("th", &[DD]),
        ("t.", &[DD]),
        ("n", &[Nn]),
        ("l", &[Nn]),
        ("L", &[Nn]),
        ("l/", &[Nn]),
        ("n.", &[Nn]),
        ("k", &[Kk]),
        ("g", &[Kk]),
        ("N", &[Kk]),
        ("x", &[Kk]),
        ("kh", &[Kk]),
        ("h", &[Kk]),
        ("Q", &[Kk]),
        ("C", &[Ih]),
        ("G", &[Kk]),
        ("tS", &[CH]),
        ("dZ", &[CH]),
        ("S", &[CH]),
        ("Z", &[CH]),
        ("s.", &[CH]),
        ("z.", &[CH]),
        ("ts.", &[CH]),
        ("ts.h", &[CH]),
        ("tsh", &[SS]),
        ("s", &[SS]),
        ("z", &[SS]),
        ("ts", &[SS]),
        ("dz", &[SS]),
        ("c", &[SS]),
        ("r", &[RR]),
        ("R", &[RR]),
        ("*", &[RR]),
        ("RR", &[RR]),
        ("w", &[Ou]),
        ("j", &[Ih]),
        ("y", &[Ou]),
        ("Y", &[Ou]),
        ("W", &[Oh]),
        ("H", &[Ou]),
        // Vowels.
        ("a", &[Aa]),
        ("A", &[Aa]),
        ("aa", &[Aa]),
        ("&", &[Aa]),
        ("V", &[Aa]),
        ("a.", &[Aa]),
        ("e", &[E]),
        ("E", &[E]),
        ("@", &[E]),
        ("3", &[RR]),
        ("@L", &[E, Nn]),
        ("E2", &[E]),
        ("O@", &[Oh, E]),
        ("i", &[Ih]),
        ("I", &[Ih]),
        ("I2", &[Ih]),
        ("i.", &[Ih]),
        ("o", &[Oh]),
        ("O", &[Oh]),
        ("0", &[Oh]),
        ("oe", &[Oh]),
        ("eo", &[Oh]),
        ("O~", &[Oh]),
        ("u", &[Ou]),
        ("U", &[Ou]),
        ("yu", &[Ou]),
        ("u.", &[Ou]),
        ("a~", &[Aa]),
        ("E~", &[E]),
        ("W~", &[Oh]),
        ("o~", &[Oh]),
        ("y~", &[Ou]),
        // Diphthongs.
        ("aI", &[Aa, Ih]),
        ("aU", &[Aa, Ou]),
        ("eI", &[E, Ih]),
        ("OI", &[Oh, Ih]),
        ("oU", &[Oh, Ou]),
        ("@U", &[Oh, Ou]),
        ("I@", &[Ih, E]),
        ("e@", &[E, E]),
        ("U@", &[Ou, E]),
        ("aI@", &[Aa, Ih]),
        ("aU@", &[Aa, Ou]),
        ("OY", &[Oh, Ih]),
        ("ai", &[Aa, Ih]),
        ("au", &[Aa, Ou]),
        ("ei", &[E, Ih]),
        ("oi", &[Oh, Ih]),
        ("ou", &[Oh, Ou]),
        ("iE", &[Ih, E]),
        ("uai", &[Ou, Aa, Ih]),
        ("uo", &[Ou, Oh]),
        ("ia", &[Ih, Aa]),
        ("ua", &[Ou, Aa]),
        ("iou", &[Ih, Oh, Ou]),
        ("uei", &[Ou, E, Ih]),
        ("ye", &[Ou, E]),
        ("ie", &[Ih, E]),
        ("ue", &[Ou, E]),
    ];
    if let Some((_, v)) = table.iter().find(|(k, _)| *k == core) {
        return v.to_vec();
    }
    // Cantonese finals (aang, aai, ung, …) follow the Jyutping rules.
    if core.chars().all(|c| c.is_ascii_lowercase()) {
        let v = facerig::viseme::jyutping(&core);
        if v != [Sil] {
            return v;
        }
    }
    generic_visemes(&core)
}

/// The documented fallback: vowel letters → vowel visemes; otherwise the first letter's place.
fn generic_visemes(s: &str) -> Vec<Viseme> {
    use Viseme::*;
    let vowels: Vec<Viseme> = s
        .chars()
        .filter_map(|c| match c.to_ascii_lowercase() {
            'a' | '&' => Some(Aa),
            'e' | '@' | '3' => Some(E),
            'i' => Some(Ih),
            'o' => Some(Oh),
            'u' | 'y' | 'w' => Some(Ou),
            _ => None,
        })
        .collect();
    if !vowels.is_empty() {
        let mut v = vowels;
        v.dedup();
        v.truncate(3);
        return v;
    }
    vec![match s.chars().next().map(|c| c.to_ascii_lowercase()) {
        Some('p' | 'b' | 'm') => PP,
        Some('f' | 'v') => FF,
        Some('t' | 'd') => DD,
        Some('n' | 'l') => Nn,
        Some('s' | 'z') => SS,
        Some('r') => RR,
        Some('k' | 'g' | 'x' | 'h' | 'q') => Kk,
        Some('j') => Ih,
        _ => Sil,
    }]
}
