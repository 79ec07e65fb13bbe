//! A GLB of several named primitives (POSITION, COLOR_0 linear RGBA u16, u16/u32 indices), so
//! the intake's part names (`skin`, `eye_l`, `teeth_upper`, `hair`…) say what each is.

use crate::gltf_io::pad4;
use glam::Vec3;

/// One primitive.
pub struct Prim {
    /// Its mesh and node name (the intake reads the part's kind from it).
    pub name: String,
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Colours, linear RGB.
    pub colors: Vec<Vec3>,
    /// Triangles.
    pub indices: Vec<u32>,
    /// Eyelid weights (`_LID`: > 0 upper lid, < 0 lower), if any.
    pub lid: Option<Vec<f32>>,
    /// Jaw weights (`_JAW`, 0..1), if any.
    pub jaw: Option<Vec<f32>>,
}

/// Serialise, each primitive its own mesh and node under one scene.
pub fn write(prims: &[Prim], generator: &str, extras: serde_json::Value) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut push = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| -> usize {
        let off = bin.len();
        bin.extend_from_slice(bytes);
        pad4(bin, 0);
        views.push(serde_json::json!({"buffer":0,"byteOffset":off,"byteLength":bytes.len(),"target":target}));
        views.len() - 1
    };
    let f3 = |v: &[Vec3]| -> Vec<u8> {
        v.iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect()
    };
    for p in prims {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for q in &p.positions {
            lo = lo.min(*q);
            hi = hi.max(*q);
        }
        let n = p.positions.len();
        let base = accessors.len();
        let view = push(&mut bin, &f3(&p.positions), 34962);
        accessors.push(
            serde_json::json!({"bufferView":view,"componentType":5126,"count":n,"type":"VEC3",
            "min":lo.to_array(),"max":hi.to_array()}),
        );
        // Colours as normalised u16 RGBA (exact enough in the darks, a third of f32 RGB's
        // size with the alpha padding); normals are left to the reader (the intake makes them).
        let c: Vec<u8> = p
            .colors
            .iter()
            .flat_map(|c| [c.x, c.y, c.z, 1.0])
            .flat_map(|x| ((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes())
            .collect();
        let view = push(&mut bin, &c, 34962);
        accessors.push(serde_json::json!({"bufferView":view,"componentType":5123,"normalized":true,"count":n,"type":"VEC4"}));
        let (idx, ct): (Vec<u8>, u32) = if n <= 65536 {
            (
                p.indices
                    .iter()
                    .flat_map(|&i| (i as u16).to_le_bytes())
                    .collect(),
                5123,
            )
        } else {
            (
                p.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
                5125,
            )
        };
        let view = push(&mut bin, &idx, 34963);
        accessors.push(serde_json::json!({"bufferView":view,"componentType":ct,"count":p.indices.len(),"type":"SCALAR"}));
        let mut attributes = serde_json::json!({"POSITION": base, "COLOR_0": base + 1});
        if let Some(lid) = &p.lid {
            let b: Vec<u8> = lid.iter().flat_map(|x| x.to_le_bytes()).collect();
            let view = push(&mut bin, &b, 34962);
            accessors.push(serde_json::json!({"bufferView":view,"componentType":5126,"count":n,"type":"SCALAR"}));
            attributes["_LID"] = serde_json::json!(accessors.len() - 1);
        }
        if let Some(jaw) = &p.jaw {
            let b: Vec<u8> = jaw.iter().flat_map(|x| x.to_le_bytes()).collect();
            let view = push(&mut bin, &b, 34962);
            accessors.push(serde_json::json!({"bufferView":view,"componentType":5126,"count":n,"type":"SCALAR"}));
            attributes["_JAW"] = serde_json::json!(accessors.len() - 1);
        }
        meshes.push(serde_json::json!({"name": p.name, "primitives": [{
            "attributes": attributes,
            "indices": base + 2, "mode": 4
        }]}));
        nodes.push(serde_json::json!({"mesh": meshes.len() - 1, "name": p.name}));
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": generator, "extras": extras},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    crate::gltf_io::glb_container(&json, &bin)
}
