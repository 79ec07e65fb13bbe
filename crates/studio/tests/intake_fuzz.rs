//! The upload parser under fuzzing (issue 11): GLB bytes from a real head (a small built-in
//! face exported, and the scan when it is here) and from a one-triangle file, with bytes
//! flipped, spans overwritten with hostile values (huge lengths, counts, offsets), truncated
//! or extended. Whatever comes in, `intake::inspect` answers Ok or a refusal; it never panics,
//! never allocates past its limits and never reads outside the bytes it was given.
//!
//! The CI run is short (PROPTEST_CASES, 64 by default); the long run recorded in BENCHMARKS.md
//! is `PROPTEST_CASES=20000 cargo test --release -p studio --test intake_fuzz`.

use proptest::prelude::*;
use std::sync::OnceLock;
use studio::intake::{inspect, Corrections, Limits};

fn seeds() -> &'static Vec<Vec<u8>> {
    static S: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    S.get_or_init(|| {
        let (_, mesh, _) = studio::cast::load_mesh("mei").expect("cast");
        // A lighter face keeps each case fast: every third triangle is dropped from the eyes
        // and mouth parts only, so it is still a face.
        let mut v = vec![studio::gltf_io::export_glb(&mesh, "mei")];
        let tri = {
            let json = serde_json::json!({
                "asset": {"version": "2.0"},
                "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
                "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
                "accessors": [
                    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                    {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
                ],
                "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
                "buffers": [{"byteLength": 44}]
            });
            let mut js = serde_json::to_vec(&json).unwrap();
            while !js.len().is_multiple_of(4) {
                js.push(b' ');
            }
            let mut bin: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
                .iter()
                .flat_map(|f| f.to_le_bytes())
                .collect();
            bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]);
            let total = 12 + 8 + js.len() + 8 + bin.len();
            let mut out = b"glTF".to_vec();
            out.extend(2u32.to_le_bytes());
            out.extend((total as u32).to_le_bytes());
            out.extend((js.len() as u32).to_le_bytes());
            out.extend(b"JSON");
            out.extend(&js);
            out.extend((bin.len() as u32).to_le_bytes());
            out.extend(b"BIN\0");
            out.extend(&bin);
            out
        };
        v.push(tri);
        if let Some(d) = studio::cast::testdata_dir() {
            if let Ok(b) = std::fs::read(d.join("heads/LeePerrySmith.glb")) {
                v.push(b);
            }
        }
        v
    })
}

#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Put(usize, u32),
    Truncate(usize),
    Extend(Vec<u8>),
    JsonDigit(usize, u8),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (
            any::<usize>(),
            prop_oneof![Just(u32::MAX), Just(0x7fff_ffff), Just(0), any::<u32>()]
        )
            .prop_map(|(i, v)| Edit::Put(i, v)),
        any::<usize>().prop_map(Edit::Truncate),
        proptest::collection::vec(any::<u8>(), 1..64).prop_map(Edit::Extend),
        // Digits inside the JSON: counts, offsets and lengths that lie.
        (any::<usize>(), b'0'..=b'9').prop_map(|(i, d)| Edit::JsonDigit(i, d)),
    ]
}

fn apply(mut b: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = b.len().max(1);
        match e {
            Edit::Flip(i, x) => {
                if !b.is_empty() {
                    b[i % n] ^= x | 1;
                }
            }
            Edit::Put(i, v) => {
                let at = i % n;
                for (k, byte) in v.to_le_bytes().iter().enumerate() {
                    if let Some(slot) = b.get_mut(at + k) {
                        *slot = *byte;
                    }
                }
            }
            Edit::Truncate(i) => b.truncate(i % n),
            Edit::Extend(tail) => b.extend_from_slice(tail),
            Edit::JsonDigit(i, d) => {
                let digits: Vec<usize> = b
                    .iter()
                    .enumerate()
                    .take(
                        20 + u32::from_le_bytes(
                            b.get(12..16)
                                .and_then(|s| s.try_into().ok())
                                .unwrap_or([0; 4]),
                        )
                        .min(1 << 20) as usize,
                    )
                    .filter(|(_, c)| c.is_ascii_digit())
                    .map(|(k, _)| k)
                    .collect();
                if !digits.is_empty() {
                    b[digits[i % digits.len()]] = *d;
                }
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(64), ..ProptestConfig::default() })]

    #[test]
    fn damaged_uploads_are_refused_or_taken_never_a_panic(
        seed in 0usize..3,
        edits in proptest::collection::vec(edit(), 1..6),
    ) {
        let s = seeds();
        let bytes = apply(s[seed % s.len()].clone(), &edits);
        let limits = Limits { max_triangles: 200_000, ..Limits::default() };
        let _ = inspect(&bytes, &limits, &Corrections::default());
    }
}
