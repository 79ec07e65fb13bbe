//! Reading a glTF's data: accessors by component type (so `KHR_mesh_quantization`'s
//! normalised integers are read too), index lists, and Draco-compressed primitives, each
//! checked against the intake's limits before anything is allocated.

use super::container::{view_bytes, Container};
use super::{Limits, Refusal};
use glam::Vec3;
use serde_json::Value;

pub(super) fn arr<'a>(j: &'a Value, k: &str) -> &'a [Value] {
    j.get(k)
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[])
}

pub(super) fn idx(v: &Value, k: &str) -> Option<usize> {
    v.get(k).and_then(Value::as_u64).map(|u| u as usize)
}

/// Read an accessor as floats (`comps` per element), normalised integers scaled as glTF says.
pub(super) fn read_accessor(
    c: &Container,
    a: usize,
    limits: &Limits,
) -> Result<(Vec<f32>, usize), Refusal> {
    let acc = arr(&c.json, "accessors")
        .get(a)
        .ok_or_else(|| Refusal::Json(format!("accessor {a} does not exist")))?;
    if acc.get("sparse").is_some() {
        return Err(Refusal::Json(format!(
            "accessor {a} is sparse; re-export with sparse accessors baked (`npx @gltf-transform/cli copy`)"
        )));
    }
    let comps = match acc.get("type").and_then(Value::as_str).unwrap_or("") {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        t => return Err(Refusal::Json(format!("accessor {a} has type {t:?}"))),
    };
    let ct = acc
        .get("componentType")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let size = match ct {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        5125 | 5126 => 4,
        _ => {
            return Err(Refusal::Json(format!(
                "accessor {a} has component type {ct}"
            )))
        }
    };
    let norm = acc
        .get("normalized")
        .and_then(Value::as_bool)
        .unwrap_or(false);
    let count = idx(acc, "count").unwrap_or(0);
    if count > limits.max_elements {
        return Err(Refusal::TooMany {
            what: "elements in one accessor",
            n: count,
            limit: limits.max_elements,
        });
    }
    let Some(view) = idx(acc, "bufferView") else {
        return Ok((vec![0.0; count * comps], comps));
    };
    let (bytes, stride) = view_bytes(&c.json, &c.buffers, view)?;
    let elem = size * comps;
    let stride = if stride == 0 { elem } else { stride };
    let off = idx(acc, "byteOffset").unwrap_or(0);
    if count > 0 {
        let end = off
            .checked_add(stride.saturating_mul(count - 1))
            .and_then(|x| x.checked_add(elem));
        if end.is_none_or(|e| e > bytes.len()) {
            return Err(Refusal::ChunkLies(format!(
                "accessor {a} ({count} × {elem} bytes) runs past its bufferView ({} bytes)",
                bytes.len()
            )));
        }
    }
    let mut out = Vec::with_capacity(count * comps);
    for i in 0..count {
        let base = off + i * stride;
        for k in 0..comps {
            let p = base + k * size;
            let b = &bytes[p..p + size];
            let v = match ct {
                5120 => {
                    let x = f32::from(b[0] as i8);
                    if norm {
                        (x / 127.0).max(-1.0)
                    } else {
                        x
                    }
                }
                5121 => {
                    let x = f32::from(b[0]);
                    if norm {
                        x / 255.0
                    } else {
                        x
                    }
                }
                5122 => {
                    let x = f32::from(i16::from_le_bytes([b[0], b[1]]));
                    if norm {
                        (x / 32767.0).max(-1.0)
                    } else {
                        x
                    }
                }
                5123 => {
                    let x = f32::from(u16::from_le_bytes([b[0], b[1]]));
                    if norm {
                        x / 65535.0
                    } else {
                        x
                    }
                }
                5125 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                _ => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            };
            out.push(v);
        }
    }
    Ok((out, comps))
}

/// Indices are read exactly (u32 through f32 would round above 2^24).
pub(super) fn read_indices(c: &Container, a: usize) -> Result<Vec<u32>, Refusal> {
    let acc = arr(&c.json, "accessors")
        .get(a)
        .ok_or_else(|| Refusal::Json(format!("accessor {a} does not exist")))?;
    let ct = acc
        .get("componentType")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let size = match ct {
        5121 => 1,
        5123 => 2,
        5125 => 4,
        _ => {
            return Err(Refusal::Json(format!(
                "index accessor {a} has component type {ct}"
            )))
        }
    };
    let count = idx(acc, "count").unwrap_or(0);
    let view = idx(acc, "bufferView")
        .ok_or_else(|| Refusal::Json(format!("index accessor {a} has no bufferView")))?;
    let (bytes, stride) = view_bytes(&c.json, &c.buffers, view)?;
    let stride = if stride == 0 { size } else { stride };
    let off = idx(acc, "byteOffset").unwrap_or(0);
    if count > 0 {
        let end = off
            .checked_add(stride.saturating_mul(count - 1))
            .and_then(|x| x.checked_add(size));
        if end.is_none_or(|e| e > bytes.len()) {
            return Err(Refusal::ChunkLies(format!(
                "index accessor {a} runs past its bufferView"
            )));
        }
    }
    Ok((0..count)
        .map(|i| {
            let p = off + i * stride;
            match size {
                1 => u32::from(bytes[p]),
                2 => u32::from(u16::from_le_bytes([bytes[p], bytes[p + 1]])),
                _ => u32::from_le_bytes([bytes[p], bytes[p + 1], bytes[p + 2], bytes[p + 3]]),
            }
        })
        .collect())
}

/// A `KHR_draco_mesh_compression` primitive decoded (pure Rust, `draco-core`): positions and
/// triangles. A damaged bitstream is a refusal, never a panic of ours or the decoder's.
pub(super) fn draco_primitive(
    c: &Container,
    ext: &Value,
    limits: &Limits,
) -> Result<(Vec<Vec3>, Vec<u32>), Refusal> {
    let damaged =
        |why: String| Refusal::Json(format!("the Draco-compressed geometry is damaged: {why}"));
    let view = idx(ext, "bufferView").ok_or_else(|| damaged("no bufferView".into()))?;
    let pos_id = ext
        .pointer("/attributes/POSITION")
        .and_then(Value::as_u64)
        .ok_or_else(|| damaged("no POSITION attribute".into()))? as u32;
    let (bytes, _) = view_bytes(&c.json, &c.buffers, view)?;
    let max = limits.max_elements;
    let decoded = std::panic::catch_unwind(|| -> Result<(Vec<Vec3>, Vec<u32>), String> {
        let mut buf = draco_core::DecoderBuffer::new(bytes);
        let mut mesh = draco_core::Mesh::new();
        draco_core::MeshDecoder::new()
            .decode(&mut buf, &mut mesh)
            .map_err(|e| format!("{e:?}"))?;
        if mesh.num_points() > max || mesh.num_faces() > max {
            return Err(format!(
                "{} points, {} faces",
                mesh.num_points(),
                mesh.num_faces()
            ));
        }
        let att = mesh
            .attribute_by_unique_id(pos_id)
            .ok_or("the POSITION attribute is not in the bitstream")?;
        if att.data_type() != draco_core::DataType::Float32 || att.num_components() != 3 {
            return Err("positions are not three floats".into());
        }
        let stride = att.byte_stride().max(12) as usize;
        let data = att.buffer().data();
        let mut pos = Vec::with_capacity(mesh.num_points());
        for p in 0..mesh.num_points() {
            let i = att.mapped_index(draco_core::PointIndex(p as u32)).0 as usize;
            let o = i * stride;
            let f = |k: usize| {
                data.get(o + 4 * k..o + 4 * k + 4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            };
            match (f(0), f(1), f(2)) {
                (Some(x), Some(y), Some(z)) => pos.push(Vec3::new(x, y, z)),
                _ => return Err("a position lies outside its buffer".into()),
            }
        }
        let mut idx = Vec::with_capacity(mesh.num_faces() * 3);
        for f in 0..mesh.num_faces() {
            let face = mesh.face(draco_core::FaceIndex(f as u32));
            idx.extend(face.iter().map(|p| p.0));
        }
        Ok((pos, idx))
    })
    .map_err(|_| damaged("the decoder gave up".into()))?;
    decoded.map_err(damaged)
}
