//! glTF 2.0 import (any mesh, node transforms applied) and GLB export of our meshes.

use anyhow::{bail, Context};
use facerig::{Mesh, Part};
use glam::{Mat3, Mat4, Vec3};
use std::path::Path;

/// Load every triangle primitive of the default scene as one mesh, in world space.
/// Vertices take their `COLOR_0` where the file has one, else `skin` (the scan has no
/// texture); all are skin. The one glTF loader: the service, the CLI and the benchmarks use it.
pub fn import(path: &Path, skin: Vec3) -> anyhow::Result<Mesh> {
    let (doc, buffers, _) =
        gltf::import(path).with_context(|| format!("cannot read glTF {}", path.display()))?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .context("glTF file has no scene")?;
    let mut mesh = Mesh::default();
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if let Some(m) = node.mesh() {
            let nmat = Mat3::from_mat4(world).inverse().transpose();
            for prim in m.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let pos: Vec<Vec3> = reader
                    .read_positions()
                    .with_context(|| {
                        format!(
                            "mesh `{}` primitive {} has no POSITION accessor",
                            m.index(),
                            prim.index()
                        )
                    })?
                    .map(|p| world.transform_point3(Vec3::from(p)))
                    .collect();
                let nrm: Vec<Vec3> = match reader.read_normals() {
                    Some(n) => n
                        .map(|n| (nmat * Vec3::from(n)).normalize_or_zero())
                        .collect(),
                    None => vec![Vec3::Z; pos.len()],
                };
                let idx: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..pos.len() as u32).collect(),
                };
                let base = mesh.positions.len() as u32;
                if let Some(bad) = idx.iter().find(|&&i| i as usize >= pos.len()) {
                    bail!("index {bad} out of range in primitive {}", prim.index());
                }
                match reader.read_colors(0) {
                    Some(c) => {
                        let c: Vec<Vec3> = c.into_rgb_f32().map(Vec3::from).collect();
                        if c.len() != pos.len() {
                            bail!("COLOR_0 of primitive {} has the wrong length", prim.index());
                        }
                        mesh.colors.extend(c);
                    }
                    None => mesh.colors.extend(std::iter::repeat_n(skin, pos.len())),
                }
                mesh.gloss.extend(std::iter::repeat_n(0.08, pos.len()));
                mesh.parts
                    .extend(std::iter::repeat_n(Part::Skin, pos.len()));
                mesh.positions.extend(pos);
                mesh.normals.extend(nrm);
                // Flip winding if the node mirrors.
                let flip = world.determinant() < 0.0;
                for t in idx.chunks_exact(3) {
                    if flip {
                        mesh.indices
                            .extend_from_slice(&[t[0] + base, t[2] + base, t[1] + base]);
                    } else {
                        mesh.indices
                            .extend_from_slice(&[t[0] + base, t[1] + base, t[2] + base]);
                    }
                }
            }
        }
        for c in node.children() {
            stack.push((c, world));
        }
    }
    if mesh.positions.is_empty() {
        bail!("glTF file {} has no triangle meshes", path.display());
    }
    mesh.recompute_normals();
    Ok(mesh)
}

/// Pad to a multiple of 4 bytes (glTF chunk and view alignment).
pub fn pad4(v: &mut Vec<u8>, byte: u8) {
    while !v.len().is_multiple_of(4) {
        v.push(byte);
    }
}

/// Serialise a mesh as a GLB: POSITION, NORMAL, COLOR_0 (linear RGB float) and u32 indices.
pub fn export_glb(mesh: &Mesh, name: &str) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut push = |bytes: &[u8], target: u32| {
        let off = bin.len();
        bin.extend_from_slice(bytes);
        pad4(&mut bin, 0);
        views.push(serde_json::json!({"buffer":0,"byteOffset":off,"byteLength":bytes.len(),"target":target}));
    };
    let f3 = |v: &[Vec3]| -> Vec<u8> {
        v.iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect()
    };
    push(&f3(&mesh.positions), 34962);
    push(&f3(&mesh.normals), 34962);
    push(&f3(&mesh.colors), 34962);
    let idx: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    push(&idx, 34963);
    let (lo, hi) = mesh.bounds();
    let n = mesh.positions.len();
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "facegreet"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "COLOR_0": 2},
            "indices": 3, "mode": 4
        }]}],
        "accessors": [
            {"bufferView":0,"componentType":5126,"count":n,"type":"VEC3","min":lo.to_array(),"max":hi.to_array()},
            {"bufferView":1,"componentType":5126,"count":n,"type":"VEC3"},
            {"bufferView":2,"componentType":5126,"count":n,"type":"VEC3"},
            {"bufferView":3,"componentType":5125,"count":mesh.indices.len(),"type":"SCALAR"}
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    glb_container(&json, &bin)
}

/// The GLB container: the header, the JSON chunk (space-padded) and the BIN chunk (whose
/// views the caller padded to 4 bytes with [`pad4`]).
pub fn glb_container(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(json).unwrap_or_default();
    pad4(&mut js, b' ');
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}
