//! The file itself: GLB chunks or a glTF JSON, the buffers (the GLB blob or `data:` URIs, never
//! another file), the images' sizes from their headers, and the extensions. Everything is
//! checked against the bytes that are really there before it is used.

use super::{Limits, Refusal};
use serde_json::Value;

/// A parsed file: the JSON and the bytes of each buffer.
pub(crate) struct Container {
    pub(crate) json: Value,
    pub(crate) buffers: Vec<Vec<u8>>,
    pub(crate) kind: &'static str,
}

/// Extensions we read (or that change nothing we use).
const UNDERSTOOD: &[&str] = &[
    "KHR_mesh_quantization",
    // Decoded here (meshoptimizer's decoders), views rewritten to plain buffers.
    "EXT_meshopt_compression",
    // Decoded by `draco-core` (pure Rust).
    "KHR_draco_mesh_compression",
    "KHR_materials_unlit",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "KHR_materials_ior",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "KHR_texture_transform",
    "KHR_lights_punctual",
    "KHR_materials_variants",
    "KHR_animation_pointer",
    "VRM",
    "VRMC_vrm",
    "VRMC_springBone",
    "VRMC_materials_mtoon",
    "VRMC_node_constraint",
    "VRMC_materials_hdr_emissiveMultiplier",
    // Textures are not drawn (colours come from materials and vertex colours), so the formats
    // of images need no decoder: their headers are still checked for size.
    "EXT_texture_webp",
    "KHR_texture_basisu",
    "MSFT_texture_dds",
];

/// What to do about an extension we cannot decode.
fn how_to_reexport(ext: &str) -> Option<&'static str> {
    Some(match ext {
        "EXT_mesh_gpu_instancing" => {
            "instanced meshes are not supported; bake the instances: \
             `npx @gltf-transform/cli flatten in.glb out.glb`"
        }
        _ => return None,
    })
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// Parse the container: GLB (checked chunk by chunk) or glTF JSON.
pub(crate) fn parse(bytes: &[u8], limits: &Limits) -> Result<Container, Refusal> {
    if bytes.is_empty() {
        return Err(Refusal::Empty);
    }
    if bytes.len() as u64 > limits.max_bytes {
        return Err(Refusal::TooLarge {
            bytes: bytes.len() as u64,
            limit: limits.max_bytes,
        });
    }
    let (json_bytes, blob, glb) = if bytes.starts_with(b"glTF") {
        let (j, b) = glb_chunks(bytes)?;
        (j, b, true)
    } else if bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        (bytes, None, false)
    } else {
        return Err(Refusal::NotGltf(sniff(bytes)));
    };
    let json: Value = serde_json::from_slice(json_bytes)
        .map_err(|e| Refusal::Json(format!("the glTF JSON does not parse: {e}")))?;
    if !json.is_object() {
        return Err(Refusal::Json("the glTF JSON is not an object".into()));
    }
    let version = json
        .pointer("/asset/version")
        .and_then(Value::as_str)
        .unwrap_or("");
    if !version.starts_with("2.") {
        return Err(Refusal::Json(format!(
            "asset.version is {version:?}; only glTF 2.0 is read (convert glTF 1.0 files with Blender)"
        )));
    }
    let required = strings(&json, "extensionsRequired");
    for ext in &required {
        if let Some(how) = how_to_reexport(ext) {
            return Err(Refusal::Extension {
                name: ext.clone(),
                how: how.to_string(),
            });
        }
        if !UNDERSTOOD.contains(&ext.as_str()) {
            return Err(Refusal::Extension {
                name: ext.clone(),
                how: "this extension is not supported; re-export the file without it \
                      (`npx @gltf-transform/cli inspect in.glb` lists what a file uses)"
                    .into(),
            });
        }
    }
    // Draco or meshopt data may be present as an optional extension with a fallback; the
    // fallback is what is read, so only required ones refuse.
    let mut buffers = Vec::new();
    let list = json
        .get("buffers")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    if list.len() > limits.max_list {
        return Err(Refusal::TooMany {
            what: "buffers",
            n: list.len(),
            limit: limits.max_list,
        });
    }
    let mut blob = blob;
    for (i, b) in list.iter().enumerate() {
        let len = b.get("byteLength").and_then(Value::as_u64).unwrap_or(0);
        let fallback = b
            .pointer("/extensions/EXT_meshopt_compression/fallback")
            .and_then(Value::as_bool)
            .unwrap_or(false);
        let data = match b.get("uri").and_then(Value::as_str) {
            Some(uri) => decode_data_uri(uri).ok_or_else(|| Refusal::ExternalUri(short(uri)))?,
            // A meshopt fallback holds nothing: its views are decoded from another buffer.
            None if fallback => Vec::new(),
            None if i == 0 && glb => blob.take().ok_or(Refusal::Truncated(
                "the GLB has no BIN chunk but its first buffer needs one".into(),
            ))?,
            None => {
                return Err(Refusal::Json(format!(
                    "buffer {i} has no uri and is not the GLB's BIN chunk"
                )))
            }
        };
        if !fallback && (data.len() as u64) < len {
            return Err(Refusal::Truncated(format!(
                "buffer {i} says {len} bytes but holds {}",
                data.len()
            )));
        }
        buffers.push(data);
    }
    let mut json = json;
    decode_meshopt(&mut json, &mut buffers, limits)?;
    check_images(&json, &buffers, limits)?;
    Ok(Container {
        kind: if glb { "GLB" } else { "glTF (embedded)" },
        json,
        buffers,
    })
}

/// Names in a top-level string array.
pub(crate) fn strings(json: &Value, key: &str) -> Vec<String> {
    json.get(key)
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

fn short(s: &str) -> String {
    let mut t: String = s.chars().take(80).collect();
    if t.len() < s.len() {
        t.push('…');
    }
    t
}

/// What a file that is not glTF looks like, for the message.
fn sniff(b: &[u8]) -> String {
    let what = if b.starts_with(b"\x89PNG") {
        "a PNG image"
    } else if b.starts_with(b"\xff\xd8") {
        "a JPEG image"
    } else if b.starts_with(b"PK\x03\x04") {
        "a ZIP archive (unzip it and upload the .glb inside)"
    } else if b.get(4..8) == Some(b"ftyp") {
        "an MP4 video"
    } else if b.starts_with(b"Kaydara FBX") {
        "an FBX file (export it from Blender as glTF binary, .glb)"
    } else if b.starts_with(b"v ") || b.starts_with(b"# ") || b.starts_with(b"o ") {
        "perhaps an OBJ file (export it as glTF binary, .glb)"
    } else {
        "not glTF"
    };
    what.to_string()
}

/// The JSON and BIN chunks of a GLB, every length checked against the file.
fn glb_chunks(b: &[u8]) -> Result<(&[u8], Option<Vec<u8>>), Refusal> {
    let version = u32_at(b, 4).ok_or(Refusal::Truncated("the GLB header is cut short".into()))?;
    if version != 2 {
        return Err(Refusal::Json(format!(
            "GLB version {version}; only version 2 (glTF 2.0) is read"
        )));
    }
    let total =
        u32_at(b, 8).ok_or(Refusal::Truncated("the GLB header is cut short".into()))? as usize;
    if total > b.len() {
        return Err(Refusal::Truncated(format!(
            "the GLB says it is {total} bytes but the file has {}: it was cut short",
            b.len()
        )));
    }
    if total < 12 {
        return Err(Refusal::ChunkLies(format!(
            "the GLB says it is {total} bytes, less than its own header"
        )));
    }
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    while at < total {
        let len =
            u32_at(b, at).ok_or(Refusal::Truncated("a GLB chunk header is cut".into()))? as usize;
        let ty = u32_at(b, at + 4).ok_or(Refusal::Truncated("a GLB chunk header is cut".into()))?;
        let start = at + 8;
        let end = start.checked_add(len).filter(|&e| e <= total).ok_or_else(|| {
            Refusal::ChunkLies(format!(
                "a GLB chunk at byte {at} says it is {len} bytes, past the end of the file ({total})"
            ))
        })?;
        match ty {
            0x4E4F_534A if json.is_none() => json = Some(&b[start..end]),
            0x004E_4942 if bin.is_none() => bin = Some(b[start..end].to_vec()),
            0x4E4F_534A | 0x004E_4942 => {
                return Err(Refusal::ChunkLies("the GLB repeats a chunk".into()))
            }
            _ => {}
        }
        // Chunks are 4-byte aligned.
        at = end.div_ceil(4) * 4;
    }
    let json = json.ok_or(Refusal::ChunkLies("the GLB has no JSON chunk".into()))?;
    Ok((json, bin))
}

/// `data:[mime][;base64],payload` → bytes; anything else (a path, `file:`, `http:`) → None.
fn decode_data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (meta, payload) = rest.split_once(',')?;
    if meta.ends_with(";base64") {
        base64_decode(payload)
    } else {
        Some(payload.as_bytes().to_vec())
    }
}

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' | b'\n' | b'\r' | b' ' => continue,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Some(out)
}

/// `EXT_meshopt_compression`: every compressed view is decoded into a buffer of its own and
/// the view pointed at it, so the rest of the reader sees plain data. Attributes and triangle
/// lists are decoded (with the exponential filter for floats); index sequences and the
/// octahedral and quaternion filters (normals, tangents, rotations: nothing we read) are
/// refused or left encoded, said in the report's extensions list.
fn decode_meshopt(
    json: &mut Value,
    buffers: &mut Vec<Vec<u8>>,
    limits: &Limits,
) -> Result<(), Refusal> {
    let Some(views) = json.get_mut("bufferViews").and_then(Value::as_array_mut) else {
        return Ok(());
    };
    for (i, v) in views.iter_mut().enumerate() {
        let Some(ext) = v.pointer("/extensions/EXT_meshopt_compression").cloned() else {
            continue;
        };
        let bad = |why: &str| Refusal::Json(format!("meshopt bufferView {i}: {why}"));
        let get = |k: &str| ext.get(k).and_then(Value::as_u64).map(|x| x as usize);
        let buf = get("buffer").ok_or_else(|| bad("no buffer"))?;
        let off = get("byteOffset").unwrap_or(0);
        let len = get("byteLength").ok_or_else(|| bad("no byteLength"))?;
        let stride = get("byteStride").ok_or_else(|| bad("no byteStride"))?;
        let count = get("count").ok_or_else(|| bad("no count"))?;
        if count > limits.max_elements || stride == 0 || stride > 256 {
            return Err(bad("count or stride out of range"));
        }
        let src = buffers
            .get(buf)
            .and_then(|b| b.get(off..off.checked_add(len)?))
            .ok_or_else(|| {
                Refusal::ChunkLies(format!("meshopt bufferView {i} runs past its buffer"))
            })?;
        let mode = ext
            .get("mode")
            .and_then(Value::as_str)
            .unwrap_or("ATTRIBUTES");
        let filter = ext.get("filter").and_then(Value::as_str).unwrap_or("NONE");
        let mut data = match mode {
            "ATTRIBUTES" => decode_attributes(src, count, stride)
                .ok_or_else(|| bad("the data does not decode"))?,
            "TRIANGLES" => match stride {
                2 => meshopt::decode_index_buffer::<u16>(src, count)
                    .map_err(|_| bad("the indices do not decode"))?
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect(),
                4 => meshopt::decode_index_buffer::<u32>(src, count)
                    .map_err(|_| bad("the indices do not decode"))?
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect(),
                _ => return Err(bad("index stride is neither 2 nor 4")),
            },
            other => {
                return Err(Refusal::Extension {
                    name: "EXT_meshopt_compression".into(),
                    how: format!(
                        "its {other} mode is not decoded here; re-export with \
                         `npx @gltf-transform/cli copy in.glb out.glb` (plain buffers) or \
                         `gltfpack -i in.glb -o out.glb -noq` (without -c)"
                    ),
                })
            }
        };
        if filter == "EXPONENTIAL" {
            for w in data.chunks_exact_mut(4) {
                let v = i32::from_le_bytes([w[0], w[1], w[2], w[3]]);
                let e = v >> 24;
                let m = (v << 8) >> 8;
                let f = m as f32 * 2f32.powi(e);
                w.copy_from_slice(&f.to_le_bytes());
            }
        }
        let k = buffers.len();
        buffers.push(data);
        let mut plain =
            serde_json::json!({"buffer": k, "byteOffset": 0, "byteLength": buffers[k].len()});
        if mode == "ATTRIBUTES" {
            plain["byteStride"] = stride.into();
        }
        *v = plain;
    }
    Ok(())
}

/// meshoptimizer's vertex codec for one stride (its decoder takes the element type's size as
/// the stride; glTF allows multiples of 4 up to 256, files use a handful).
fn decode_attributes(src: &[u8], count: usize, stride: usize) -> Option<Vec<u8>> {
    // An element of `k` u32s is `4k` bytes of memory as the decoder wrote them (native order).
    macro_rules! by_stride {
        ($($k:literal)*) => {
            match stride / 4 {
                $($k => meshopt::decode_vertex_buffer::<[u32; $k]>(src, count).ok().map(|v| {
                    v.iter().flat_map(|e| e.iter().flat_map(|w| w.to_ne_bytes())).collect()
                }),)*
                _ => None,
            }
        };
    }
    if !stride.is_multiple_of(4) {
        return None;
    }
    by_stride!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32)
}

/// The bytes a buffer view covers, checked.
pub(crate) fn view_bytes<'a>(
    json: &Value,
    buffers: &'a [Vec<u8>],
    view: usize,
) -> Result<(&'a [u8], usize), Refusal> {
    let v = json
        .get("bufferViews")
        .and_then(|a| a.get(view))
        .ok_or_else(|| Refusal::Json(format!("bufferView {view} does not exist")))?;
    let buf = v.get("buffer").and_then(Value::as_u64).unwrap_or(u64::MAX) as usize;
    let data = buffers
        .get(buf)
        .ok_or_else(|| Refusal::Json(format!("bufferView {view} points at no buffer")))?;
    let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
    let len = v.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize;
    let stride = v.get("byteStride").and_then(Value::as_u64).unwrap_or(0) as usize;
    let end = off
        .checked_add(len)
        .filter(|&e| e <= data.len())
        .ok_or_else(|| {
            Refusal::ChunkLies(format!(
                "bufferView {view} ({off}+{len} bytes) runs past its buffer ({} bytes)",
                data.len()
            ))
        })?;
    Ok((&data[off..end], stride))
}

/// Width and height from an image's header (PNG, JPEG, WebP, KTX2); None when unknown.
pub fn image_size(b: &[u8]) -> Option<(u32, u32)> {
    let be = |at: usize| -> Option<u32> {
        b.get(at..at + 4)
            .map(|s| u32::from_be_bytes([s[0], s[1], s[2], s[3]]))
    };
    if b.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Some((be(16)?, be(20)?));
    }
    if b.starts_with(b"\xff\xd8") {
        let mut i = 2;
        while i + 9 < b.len() {
            if b[i] != 0xFF {
                i += 1;
                continue;
            }
            let m = b[i + 1];
            let len = usize::from(b[i + 2]) << 8 | usize::from(b[i + 3]);
            if matches!(m, 0xC0..=0xC3 | 0xC5..=0xC7 | 0xC9..=0xCB | 0xCD..=0xCF) {
                let h = u32::from(b[i + 5]) << 8 | u32::from(b[i + 6]);
                let w = u32::from(b[i + 7]) << 8 | u32::from(b[i + 8]);
                return Some((w, h));
            }
            i += 2 + len;
        }
        return None;
    }
    if b.starts_with(b"RIFF") && b.get(8..12) == Some(b"WEBP") {
        let le24 = |at: usize| -> Option<u32> {
            b.get(at..at + 3)
                .map(|s| u32::from(s[0]) | u32::from(s[1]) << 8 | u32::from(s[2]) << 16)
        };
        return match b.get(12..16)? {
            b"VP8X" => Some((le24(24)? + 1, le24(27)? + 1)),
            b"VP8L" => {
                let v = u32::from_le_bytes(b.get(21..25)?.try_into().ok()?);
                Some(((v & 0x3FFF) + 1, ((v >> 14) & 0x3FFF) + 1))
            }
            b"VP8 " => {
                let w = u32::from(u16::from_le_bytes(b.get(26..28)?.try_into().ok()?) & 0x3FFF);
                let h = u32::from(u16::from_le_bytes(b.get(28..30)?.try_into().ok()?) & 0x3FFF);
                Some((w, h))
            }
            _ => None,
        };
    }
    if b.starts_with(b"\xabKTX 20\xbb") {
        let le = |at: usize| u32_at(b, at);
        return Some((le(20)?, le(24)?));
    }
    None
}

/// Every image: no external file, and no picture larger than the limits.
fn check_images(json: &Value, buffers: &[Vec<u8>], limits: &Limits) -> Result<(), Refusal> {
    let Some(images) = json.get("images").and_then(Value::as_array) else {
        return Ok(());
    };
    if images.len() > limits.max_list {
        return Err(Refusal::TooMany {
            what: "images",
            n: images.len(),
            limit: limits.max_list,
        });
    }
    for (i, img) in images.iter().enumerate() {
        let owned;
        let bytes: &[u8] = if let Some(uri) = img.get("uri").and_then(Value::as_str) {
            owned = decode_data_uri(uri).ok_or_else(|| Refusal::ExternalUri(short(uri)))?;
            &owned
        } else if let Some(v) = img.get("bufferView").and_then(Value::as_u64) {
            view_bytes(json, buffers, v as usize)?.0
        } else {
            continue;
        };
        if let Some((w, h)) = image_size(bytes) {
            let px = u64::from(w) * u64::from(h);
            if w > limits.max_image_side
                || h > limits.max_image_side
                || px > limits.max_image_pixels
            {
                return Err(Refusal::ImageTooLarge {
                    index: i,
                    width: w,
                    height: h,
                    side: limits.max_image_side,
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_data_uris_are_read() {
        assert_eq!(
            decode_data_uri("data:application/octet-stream;base64,AAEC"),
            Some(vec![0, 1, 2])
        );
        for bad in [
            "file:///etc/passwd",
            "../secret.bin",
            "http://example.com/a.bin",
            "buffer.bin",
        ] {
            assert_eq!(decode_data_uri(bad), None, "{bad}");
        }
    }

    #[test]
    fn image_headers_give_their_size() {
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
        png.extend_from_slice(&50_000u32.to_be_bytes());
        png.extend_from_slice(&40_000u32.to_be_bytes());
        assert_eq!(image_size(&png), Some((50_000, 40_000)));
        assert_eq!(image_size(b"nothing"), None);
    }
}
