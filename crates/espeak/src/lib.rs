//! eSpeak NG, loaded at run time from Debian's `libespeak-ng1` (`libespeak-ng.so.1`).
//!
//! Synthesis runs in synchronous mode with phoneme events on: the callback receives the audio
//! in chunks together with `espeakEVENT_PHONEME` events whose `audio_position` (ms) is exact
//! for the samples delivered, so phoneme timings line up with the audio by construction.

use std::ffi::{c_char, c_int, c_short, c_uint, c_void, CStr, CString};
use std::sync::Mutex;

/// Synthesis failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SpeakError {
    /// The shared library is not installed.
    #[error(
        "eSpeak NG is not installed ({0}); install it with `apt-get install libespeak-ng1` \
         (Debian/Ubuntu) or your system's espeak-ng package"
    )]
    Missing(String),
    /// The library loaded but refused to start.
    #[error("eSpeak NG failed to initialise (is espeak-ng-data installed?)")]
    Init,
    /// No voice for this language.
    #[error("eSpeak NG has no voice `{0}` (see `espeak-ng --voices`)")]
    Voice(String),
    /// Text with a NUL byte or synthesis error.
    #[error("eSpeak NG could not speak this text: {0}")]
    Synth(String),
}

/// One phoneme as eSpeak reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct PhonemeEvent {
    /// Start in seconds from the beginning of the audio.
    pub start: f64,
    /// eSpeak's phoneme mnemonic (e.g. `aI`, `tS`, `aang1`).
    pub name: String,
}

/// Speech audio with its phonemes.
#[derive(Debug, Clone, PartialEq)]
pub struct Speech {
    /// Mono 16-bit samples.
    pub samples: Vec<i16>,
    /// Samples per second (22 050 for eSpeak NG).
    pub sample_rate: u32,
    /// Phoneme onsets in order.
    pub phonemes: Vec<PhonemeEvent>,
}

#[repr(C)]
#[derive(Clone, Copy)]
struct RawEvent {
    kind: c_int,
    unique_identifier: c_uint,
    text_position: c_int,
    length: c_int,
    audio_position: c_int,
    sample: c_int,
    user_data: *mut c_void,
    id: [u8; 8],
}

const AUDIO_OUTPUT_SYNCHRONOUS: c_int = 2;
const INITIALIZE_PHONEME_EVENTS: c_int = 0x0001;
const INITIALIZE_DONT_EXIT: c_int = 0x8000;
const EVENT_LIST_TERMINATED: c_int = 0;
const EVENT_PHONEME: c_int = 7;
const POS_CHARACTER: c_int = 1;
const CHARS_UTF8: c_uint = 1;
const PARAM_RATE: c_int = 1;
const PARAM_PITCH: c_int = 3;

/// `espeak_VOICE` (speak_lib.h).
#[repr(C)]
struct RawVoice {
    name: *const c_char,
    languages: *const c_char,
    identifier: *const c_char,
    gender: u8,
    age: u8,
    variant: u8,
    xx1: u8,
    score: c_int,
    spare: *mut c_void,
}

/// A voice eSpeak NG has.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Voice {
    /// Display name (`English (Great Britain)`).
    pub name: String,
    /// Its first language code (`en-gb`, `yue`, `cmn-latn-pinyin`).
    pub code: String,
    /// File identifier (`gmw/en`): what [`speak`] takes to use this voice.
    pub identifier: String,
}

type Callback = unsafe extern "C" fn(*mut c_short, c_int, *mut RawEvent) -> c_int;

struct Lib {
    _lib: libloading::Library,
    set_voice: unsafe extern "C" fn(*const c_char) -> c_int,
    set_param: unsafe extern "C" fn(c_int, c_int, c_int) -> c_int,
    synth: unsafe extern "C" fn(
        *const c_void,
        usize,
        c_uint,
        c_int,
        c_uint,
        c_uint,
        *mut c_uint,
        *mut c_void,
    ) -> c_int,
    synchronize: unsafe extern "C" fn() -> c_int,
    list_voices: unsafe extern "C" fn(*const RawVoice) -> *const *const RawVoice,
    rate: u32,
}

// SAFETY: eSpeak's API is global and not re-entrant; every use goes through ENGINE's mutex.
unsafe impl Send for Lib {}

/// eSpeak is process-global state: one engine, one caller at a time.
static ENGINE: Mutex<Option<Lib>> = Mutex::new(None);
/// What the callback collects during one `espeak_Synth` call (guarded by ENGINE's lock).
static SINK: Mutex<Option<(Vec<i16>, Vec<PhonemeEvent>)>> = Mutex::new(None);

unsafe extern "C" fn on_synth(wav: *mut c_short, n: c_int, events: *mut RawEvent) -> c_int {
    let Ok(mut sink) = SINK.lock() else { return 1 };
    let Some((samples, phonemes)) = sink.as_mut() else {
        return 0;
    };
    if !wav.is_null() && n > 0 {
        // SAFETY: eSpeak passes `n` valid samples at `wav` for the duration of the call.
        samples.extend_from_slice(unsafe { std::slice::from_raw_parts(wav, n as usize) });
    }
    let mut e = events;
    while !e.is_null() {
        // SAFETY: the event list is terminated by an EVENT_LIST_TERMINATED entry.
        let ev = unsafe { *e };
        if ev.kind == EVENT_LIST_TERMINATED {
            break;
        }
        if ev.kind == EVENT_PHONEME {
            let len = ev.id.iter().position(|&b| b == 0).unwrap_or(8);
            let name = String::from_utf8_lossy(&ev.id[..len]).into_owned();
            if !name.is_empty() {
                phonemes.push(PhonemeEvent {
                    start: ev.audio_position.max(0) as f64 / 1000.0,
                    name,
                });
            }
        }
        // SAFETY: still inside the terminated list.
        e = unsafe { e.add(1) };
    }
    0
}

fn load() -> Result<Lib, SpeakError> {
    let names = [
        "libespeak-ng.so.1",
        "libespeak-ng.so",
        "libespeak-ng.1.dylib",
    ];
    let mut last = String::new();
    for name in names {
        // SAFETY: loading eSpeak NG runs no initialisers with preconditions.
        match unsafe { libloading::Library::new(name) } {
            Ok(lib) => return bind(lib),
            Err(e) => last = e.to_string(),
        }
    }
    Err(SpeakError::Missing(last))
}

fn bind(lib: libloading::Library) -> Result<Lib, SpeakError> {
    let miss = |e: libloading::Error| SpeakError::Missing(e.to_string());
    // SAFETY: the signatures match speak_lib.h (eSpeak NG 1.49–1.52).
    unsafe {
        let init: unsafe extern "C" fn(c_int, c_int, *const c_char, c_int) -> c_int =
            *lib.get(b"espeak_Initialize\0").map_err(miss)?;
        let set_cb: unsafe extern "C" fn(Callback) =
            *lib.get(b"espeak_SetSynthCallback\0").map_err(miss)?;
        let set_voice = *lib.get(b"espeak_SetVoiceByName\0").map_err(miss)?;
        let set_param = *lib.get(b"espeak_SetParameter\0").map_err(miss)?;
        let synth = *lib.get(b"espeak_Synth\0").map_err(miss)?;
        let synchronize = *lib.get(b"espeak_Synchronize\0").map_err(miss)?;
        let list_voices = *lib.get(b"espeak_ListVoices\0").map_err(miss)?;
        let rate = init(
            AUDIO_OUTPUT_SYNCHRONOUS,
            0,
            std::ptr::null(),
            INITIALIZE_PHONEME_EVENTS | INITIALIZE_DONT_EXIT,
        );
        if rate <= 0 {
            return Err(SpeakError::Init);
        }
        set_cb(on_synth);
        Ok(Lib {
            _lib: lib,
            set_voice,
            set_param,
            synth,
            synchronize,
            list_voices,
            rate: rate as u32,
        })
    }
}

/// Whether eSpeak NG can be loaded here.
pub fn available() -> bool {
    speak("", "en", 170).is_ok()
}

/// Every voice the installed eSpeak NG has (its languages), from the library itself, sorted
/// by display name.
pub fn voices() -> Result<Vec<Voice>, SpeakError> {
    let mut engine = ENGINE.lock().map_err(|_| SpeakError::Init)?;
    if engine.is_none() {
        *engine = Some(load()?);
    }
    let Some(lib) = engine.as_ref() else {
        return Err(SpeakError::Init);
    };
    let text = |p: *const c_char| -> String {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: eSpeak's strings are NUL-terminated and live as long as the library.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let mut out = Vec::new();
    // SAFETY: a NULL spec lists every voice; the array is NULL-terminated and owned by
    // eSpeak (valid until the next call, which ENGINE's lock keeps out).
    unsafe {
        let list = (lib.list_voices)(std::ptr::null());
        let mut i = 0;
        while !list.is_null() {
            let v = *list.add(i);
            if v.is_null() {
                break;
            }
            let v = &*v;
            // `languages`: a priority byte, then a NUL-terminated code; the first is the one.
            let code = if v.languages.is_null() {
                String::new()
            } else {
                text(v.languages.add(1))
            };
            if !code.is_empty() {
                out.push(Voice {
                    name: text(v.name),
                    code,
                    identifier: text(v.identifier),
                });
            }
            i += 1;
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out.dedup_by(|a, b| a.code == b.code);
    Ok(out)
}

/// Speak `text` with the voice for `lang` (an eSpeak voice name such as `en`, `yue`,
/// `cmn-latn-pinyin`) at `wpm` words per minute.
pub fn speak(text: &str, lang: &str, wpm: u32) -> Result<Speech, SpeakError> {
    speak_with(text, lang, wpm, 50)
}

/// [`speak`] at a pitch (0–100; eSpeak's default is 50).
pub fn speak_with(text: &str, lang: &str, wpm: u32, pitch: u32) -> Result<Speech, SpeakError> {
    let mut engine = ENGINE.lock().map_err(|_| SpeakError::Init)?;
    if engine.is_none() {
        *engine = Some(load()?);
    }
    let Some(lib) = engine.as_ref() else {
        return Err(SpeakError::Init);
    };
    let voice = CString::new(lang).map_err(|_| SpeakError::Voice(lang.into()))?;
    let text_c = CString::new(text).map_err(|_| SpeakError::Synth("text contains NUL".into()))?;
    if let Ok(mut s) = SINK.lock() {
        *s = Some((Vec::new(), Vec::new()));
    }
    // SAFETY: eSpeak is initialised; the strings outlive the calls; in synchronous mode the
    // callback runs inside espeak_Synth, and ENGINE's lock keeps other callers out.
    let err = unsafe {
        if (lib.set_voice)(voice.as_ptr()) != 0 {
            return Err(SpeakError::Voice(lang.into()));
        }
        (lib.set_param)(PARAM_RATE, wpm.clamp(80, 450) as c_int, 0);
        (lib.set_param)(PARAM_PITCH, pitch.min(100) as c_int, 0);
        let bytes = CStr::from_ptr(text_c.as_ptr()).to_bytes_with_nul().len();
        let e = (lib.synth)(
            text_c.as_ptr() as *const c_void,
            bytes,
            0,
            POS_CHARACTER,
            0,
            CHARS_UTF8,
            std::ptr::null_mut(),
            std::ptr::null_mut(),
        );
        (lib.synchronize)();
        e
    };
    let (samples, phonemes) = SINK
        .lock()
        .ok()
        .and_then(|mut s| s.take())
        .unwrap_or_default();
    if err != 0 {
        return Err(SpeakError::Synth(format!("espeak_Synth returned {err}")));
    }
    Ok(Speech {
        samples,
        sample_rate: lib.rate,
        phonemes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speaks_english_with_phoneme_timings_inside_the_audio() {
        let s = match speak("Happy birthday", "en", 160) {
            Ok(s) => s,
            Err(SpeakError::Missing(_))
                if std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none() =>
            {
                eprintln!("eSpeak NG not installed: skipped");
                return;
            }
            Err(e) => panic!("{e}"),
        };
        assert_eq!(s.sample_rate, 22050);
        let dur = s.samples.len() as f64 / s.sample_rate as f64;
        assert!(dur > 0.5 && dur < 3.0, "{dur}");
        let names: Vec<&str> = s.phonemes.iter().map(|p| p.name.as_str()).collect();
        assert!(names.contains(&"h") && names.contains(&"b"), "{names:?}");
        assert!(s.phonemes.windows(2).all(|w| w[0].start <= w[1].start));
        assert!(s.phonemes.iter().all(|p| p.start <= dur));
        // The library lists its own voices: English and Cantonese among them.
        let v = voices().expect("voices");
        assert!(v.len() > 50, "{} voices", v.len());
        for code in ["en-gb", "yue", "fr-fr", "cmn-latn-pinyin"] {
            assert!(v.iter().any(|x| x.code == code), "{code} in {v:?}");
        }
        // Each listed identifier is a voice `speak` takes.
        for v in v
            .iter()
            .filter(|v| ["en-gb", "fr-fr", "yue", "en-us"].contains(&v.code.as_str()))
        {
            assert!(speak("a", &v.identifier, 160).is_ok(), "{v:?}");
        }
    }
}
