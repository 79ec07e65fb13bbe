//! The scene as one mesh: every triangle primitive of the default scene in world space, skinned
//! meshes in their rest pose (joints at their node transforms), morph targets at zero (the data
//! read by `accessor.rs`), and each primitive's part recognised from its names.

use super::accessor::{arr, draco_primitive, idx, read_accessor, read_indices};
use super::container::Container;
use super::{Kind, Limits, PartInfo, Refusal};
use glam::{Mat4, Quat, Vec3, Vec4};
use serde_json::Value;

/// The merged scene before orientation.
pub(crate) struct Scene {
    pub(crate) positions: Vec<Vec3>,
    pub(crate) colors: Vec<Vec3>,
    pub(crate) kinds: Vec<Kind>,
    pub(crate) indices: Vec<u32>,
    pub(crate) parts: Vec<PartInfo>,
    pub(crate) meshes: usize,
    pub(crate) skinned: bool,
    pub(crate) morph_targets: usize,
    /// A grey skin material was given a skin tone.
    pub(crate) greyed: bool,
    /// Some geometry was Draco-compressed (and decoded).
    pub(crate) draco: bool,
    /// Eyelid weights from a `_LID` vertex attribute (see `Mesh::lid_hint`); 0 elsewhere.
    pub(crate) lid: Vec<f32>,
    /// Jaw weights from a `_JAW` vertex attribute (see `Mesh::jaw_hint`); 0 elsewhere.
    pub(crate) jaw: Vec<f32>,
}

fn local_matrix(n: &Value) -> Mat4 {
    if let Some(m) = n.get("matrix").and_then(Value::as_array) {
        let v: Vec<f32> = m
            .iter()
            .filter_map(Value::as_f64)
            .map(|x| x as f32)
            .collect();
        if v.len() == 16 {
            let mut a = [0f32; 16];
            a.copy_from_slice(&v);
            return Mat4::from_cols_array(&a);
        }
    }
    let f = |k: &str, d: &[f32]| -> Vec<f32> {
        n.get(k)
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(Value::as_f64)
                    .map(|x| x as f32)
                    .collect()
            })
            .filter(|v: &Vec<f32>| v.len() == d.len())
            .unwrap_or_else(|| d.to_vec())
    };
    let t = f("translation", &[0.0, 0.0, 0.0]);
    let r = f("rotation", &[0.0, 0.0, 0.0, 1.0]);
    let s = f("scale", &[1.0, 1.0, 1.0]);
    let q = Quat::from_xyzw(r[0], r[1], r[2], r[3]);
    let q = if q.length_squared() > 1e-12 {
        q.normalize()
    } else {
        Quat::IDENTITY
    };
    Mat4::from_scale_rotation_translation(
        Vec3::new(s[0], s[1], s[2]),
        q,
        Vec3::new(t[0], t[1], t[2]),
    )
}

/// What a primitive is, from its names: (kind, the word that decided).
pub(crate) fn kind_from_names(names: &[&str]) -> (Kind, String) {
    let joined = names.join(" ").to_lowercase();
    let has = |w: &str| joined.contains(w);
    let rules: [(&[&str], Kind); 8] = [
        (&["lash", "brow", "eyeline", "eyelash"], Kind::Lashes),
        (&["teeth", "tooth"], Kind::Teeth),
        (&["tongue"], Kind::Tongue),
        (
            &[
                "iris",
                "pupil",
                "eyewhite",
                "eye_white",
                "sclera",
                "cornea",
                "eyeball",
                "eye",
            ],
            Kind::Eye,
        ),
        (
            &[
                "hair",
                "bang",
                "ponytail",
                "fringe",
                "beard",
                "moustache",
                "mustache",
            ],
            Kind::Hair,
        ),
        (
            &[
                "cloth", "shirt", "jacket", "coat", "dress", "skirt", "pants", "trouser", "shoe",
                "boot", "glove", "sock", "hoodie", "collar", "tie",
            ],
            Kind::Clothes,
        ),
        (
            &[
                "hat", "cap", "glass", "helmet", "earring", "necklace", "accessor", "armor",
                "armour",
            ],
            Kind::Accessory,
        ),
        (
            &["face", "head", "skin", "body", "neck", "mouth", "lip"],
            Kind::Skin,
        ),
    ];
    for (words, k) in rules {
        if let Some(w) = words.iter().find(|w| has(w)) {
            return (k, format!("named “{w}”"));
        }
    }
    (Kind::Skin, "no telling name: taken as skin".into())
}

/// sRGB-free: glTF factors are linear already.
fn material_colour(json: &Value, m: Option<usize>) -> (Option<Vec3>, String, bool) {
    let Some(mat) = m.and_then(|i| arr(json, "materials").get(i)) else {
        return (None, String::new(), false);
    };
    let name = mat
        .get("name")
        .and_then(Value::as_str)
        .unwrap_or("")
        .to_string();
    let pbr = mat.get("pbrMetallicRoughness");
    let textured = pbr.and_then(|p| p.get("baseColorTexture")).is_some();
    let f = pbr
        .and_then(|p| p.get("baseColorFactor"))
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_f64)
                .map(|x| x as f32)
                .collect::<Vec<_>>()
        })
        .filter(|v| v.len() == 4)
        .map(|v| Vec3::new(v[0], v[1], v[2]));
    (f, name, textured)
}

/// Gather the scene.
pub(crate) fn gather(c: &Container, limits: &Limits) -> Result<Scene, Refusal> {
    let json = &c.json;
    let nodes = arr(json, "nodes");
    let meshes = arr(json, "meshes");
    for (what, n) in [("nodes", nodes.len()), ("meshes", meshes.len())] {
        if n > limits.max_list {
            return Err(Refusal::TooMany {
                what,
                n,
                limit: limits.max_list,
            });
        }
    }
    // World matrices of every node reached from the scene (cycles and depth checked).
    let scene_i = idx(json, "scene").unwrap_or(0);
    let roots: Vec<usize> = arr(json, "scenes")
        .get(scene_i)
        .map(|s| {
            arr(s, "nodes")
                .iter()
                .filter_map(Value::as_u64)
                .map(|u| u as usize)
                .collect()
        })
        .unwrap_or_else(|| (0..nodes.len()).collect());
    let mut world: Vec<Option<Mat4>> = vec![None; nodes.len()];
    let mut order = Vec::new();
    let mut stack: Vec<(usize, Mat4, usize)> = roots
        .iter()
        .rev()
        .map(|&r| (r, Mat4::IDENTITY, 0))
        .collect();
    while let Some((n, parent, depth)) = stack.pop() {
        let node = nodes
            .get(n)
            .ok_or_else(|| Refusal::Json(format!("node {n} does not exist")))?;
        if world[n].is_some() {
            return Err(Refusal::Json(format!(
                "node {n} is reached twice: the node tree has a cycle or a shared child"
            )));
        }
        if depth > 128 {
            return Err(Refusal::Json("the node tree is deeper than 128".into()));
        }
        let w = parent * local_matrix(node);
        world[n] = Some(w);
        order.push(n);
        for ch in arr(node, "children").iter().filter_map(Value::as_u64) {
            stack.push((ch as usize, w, depth + 1));
        }
    }
    // Count before reading: triangles and primitives.
    let mut tris = 0usize;
    let mut prims = 0usize;
    for &n in &order {
        if let Some(m) = idx(&nodes[n], "mesh").and_then(|m| meshes.get(m)) {
            for p in arr(m, "primitives") {
                prims += 1;
                if p.get("mode").and_then(Value::as_u64).unwrap_or(4) != 4 {
                    continue;
                }
                let count = match idx(p, "indices") {
                    Some(a) => arr(json, "accessors").get(a).and_then(|a| idx(a, "count")),
                    None => p
                        .pointer("/attributes/POSITION")
                        .and_then(Value::as_u64)
                        .and_then(|a| arr(json, "accessors").get(a as usize))
                        .and_then(|a| idx(a, "count")),
                };
                tris += count.unwrap_or(0) / 3;
            }
        }
    }
    if prims > limits.max_primitives {
        return Err(Refusal::TooMany {
            what: "mesh primitives",
            n: prims,
            limit: limits.max_primitives,
        });
    }
    if tris > limits.max_triangles {
        return Err(Refusal::TooManyTriangles {
            n: tris,
            limit: limits.max_triangles,
        });
    }
    let mut s = Scene {
        positions: Vec::new(),
        colors: Vec::new(),
        kinds: Vec::new(),
        indices: Vec::new(),
        parts: Vec::new(),
        meshes: 0,
        skinned: false,
        morph_targets: 0,
        greyed: false,
        draco: false,
        lid: Vec::new(),
        jaw: Vec::new(),
    };
    let skins = arr(json, "skins");
    for &n in &order {
        let node = &nodes[n];
        let Some(mi) = idx(node, "mesh") else {
            continue;
        };
        let mesh = meshes
            .get(mi)
            .ok_or_else(|| Refusal::Json(format!("node {n} points at no mesh {mi}")))?;
        s.meshes += 1;
        let node_world = world[n].unwrap_or(Mat4::IDENTITY);
        // Skinned: joints at their rest transforms (the node's own transform is ignored, as
        // glTF says).
        let skin = idx(node, "skin").and_then(|k| skins.get(k));
        let joint_mats: Option<Vec<Mat4>> = match skin {
            Some(sk) => {
                s.skinned = true;
                let joints: Vec<usize> = arr(sk, "joints")
                    .iter()
                    .filter_map(Value::as_u64)
                    .map(|u| u as usize)
                    .collect();
                let ibm = match idx(sk, "inverseBindMatrices") {
                    Some(a) => {
                        let (v, comps) = read_accessor(c, a, limits)?;
                        if comps != 16 || v.len() / 16 < joints.len() {
                            return Err(Refusal::Json(
                                "a skin's inverse bind matrices are short".into(),
                            ));
                        }
                        v.chunks_exact(16)
                            .map(|m| {
                                let mut a = [0f32; 16];
                                a.copy_from_slice(m);
                                Mat4::from_cols_array(&a)
                            })
                            .collect()
                    }
                    None => vec![Mat4::IDENTITY; joints.len()],
                };
                Some(
                    joints
                        .iter()
                        .zip(ibm)
                        .map(|(&j, ib)| {
                            world.get(j).copied().flatten().unwrap_or(Mat4::IDENTITY) * ib
                        })
                        .collect(),
                )
            }
            None => None,
        };
        let mesh_name = mesh.get("name").and_then(Value::as_str).unwrap_or("");
        let node_name = node.get("name").and_then(Value::as_str).unwrap_or("");
        for (pi, p) in arr(mesh, "primitives").iter().enumerate() {
            if p.get("mode").and_then(Value::as_u64).unwrap_or(4) != 4 {
                continue;
            }
            s.morph_targets += arr(p, "targets").len();
            let draco = p.pointer("/extensions/KHR_draco_mesh_compression");
            let (mut pts, draco_idx) = match draco {
                Some(ext) => {
                    let (pts, idx) = draco_primitive(c, ext, limits)?;
                    s.draco = true;
                    (pts, Some(idx))
                }
                None => {
                    let pa = p
                        .pointer("/attributes/POSITION")
                        .and_then(Value::as_u64)
                        .ok_or_else(|| {
                            Refusal::Json(format!("mesh {mi} primitive {pi} has no POSITION"))
                        })? as usize;
                    let (pos, comps) = read_accessor(c, pa, limits)?;
                    if comps != 3 {
                        return Err(Refusal::Json(format!("mesh {mi} POSITION is not VEC3")));
                    }
                    let pts: Vec<Vec3> = pos
                        .chunks_exact(3)
                        .map(|v| Vec3::new(v[0], v[1], v[2]))
                        .collect();
                    (pts, None)
                }
            };
            let nv = pts.len();
            match &joint_mats {
                Some(jm) => {
                    let jo = p.pointer("/attributes/JOINTS_0").and_then(Value::as_u64);
                    let we = p.pointer("/attributes/WEIGHTS_0").and_then(Value::as_u64);
                    if let (Some(jo), Some(we), None) = (jo, we, draco) {
                        let (j, _) = read_accessor(c, jo as usize, limits)?;
                        let (w, _) = read_accessor(c, we as usize, limits)?;
                        if j.len() < nv * 4 || w.len() < nv * 4 {
                            return Err(Refusal::Json(
                                "JOINTS_0/WEIGHTS_0 are shorter than POSITION".into(),
                            ));
                        }
                        for (v, pt) in pts.iter_mut().enumerate() {
                            let mut acc = Vec4::ZERO;
                            let mut tw = 0.0;
                            for k in 0..4 {
                                let wk = w[v * 4 + k];
                                if wk <= 0.0 {
                                    continue;
                                }
                                let m = jm
                                    .get(j[v * 4 + k] as usize)
                                    .copied()
                                    .unwrap_or(Mat4::IDENTITY);
                                acc += wk * (m * pt.extend(1.0));
                                tw += wk;
                            }
                            if tw > 1e-6 {
                                *pt = acc.truncate() / tw;
                            } else {
                                *pt = node_world.transform_point3(*pt);
                            }
                        }
                    } else {
                        for pt in &mut pts {
                            *pt = node_world.transform_point3(*pt);
                        }
                    }
                }
                None => {
                    for pt in &mut pts {
                        *pt = node_world.transform_point3(*pt);
                    }
                }
            }
            let idxs = match (draco_idx, idx(p, "indices")) {
                (Some(d), _) => d,
                (None, Some(a)) => read_indices(c, a)?,
                (None, None) => (0..nv as u32).collect(),
            };
            if let Some(bad) = idxs.iter().find(|&&i| i as usize >= nv) {
                return Err(Refusal::Json(format!(
                    "mesh {mi} primitive {pi} has index {bad} but {nv} vertices"
                )));
            }
            let (factor, mat_name, textured) = material_colour(json, idx(p, "material"));
            let (kind, why) = kind_from_names(&[&mat_name, mesh_name, node_name]);
            let vcol: Option<Vec<Vec3>> =
                match p.pointer("/attributes/COLOR_0").and_then(Value::as_u64) {
                    Some(a) => {
                        let (v, comps) = read_accessor(c, a as usize, limits)?;
                        if comps < 3 || v.len() / comps != nv {
                            return Err(Refusal::Json("COLOR_0 has the wrong length".into()));
                        }
                        Some(
                            v.chunks_exact(comps)
                                .map(|x| Vec3::new(x[0], x[1], x[2]))
                                .collect(),
                        )
                    }
                    None => None,
                };
            // A textured material with a white factor says nothing of its colour; the part's
            // usual colour stands in (textures are not drawn).
            // A washed-out skin (grey or lavender, saturation under 0.25) is an exporter's
            // default on an untextured scan, not a colour anyone chose for a face: it gets a
            // skin tone (the report says so).
            let grey =
                |f: Vec3| f.max_element() - f.min_element() < 0.25 * f.max_element().max(1e-6);
            let base = match factor {
                Some(f) if kind == Kind::Skin && grey(f) => {
                    s.greyed = true;
                    kind.default_colour()
                }
                Some(f) if !(textured && f.min_element() > 0.99) => f,
                // COLOR_0 with no factor is the colour itself: glTF's default material is
                // white. Multiplied by the part's usual colour, every vertex-coloured head came
                // out darker and redder than its file (the cast's skins orange, Rosa's and
                // Walter's white hair brown, the tongue near black).
                None if vcol.is_some() && !textured => Vec3::ONE,
                _ => kind.default_colour(),
            };
            let base_i = s.positions.len() as u32;
            for v in 0..nv {
                s.colors.push(vcol.as_ref().map_or(base, |vc| vc[v] * base));
            }
            s.kinds.extend(std::iter::repeat_n(kind, nv));
            // Lids of skin, where the file says which vertices they are.
            match p.pointer("/attributes/_LID").and_then(Value::as_u64) {
                Some(a) => {
                    let (v, comps) = read_accessor(c, a as usize, limits)?;
                    if comps != 1 || v.len() != nv {
                        return Err(Refusal::Json("_LID has the wrong length".into()));
                    }
                    s.lid.extend(v.iter().map(|x| x.clamp(-1.0, 1.0)));
                }
                None => s.lid.extend(std::iter::repeat_n(0.0, nv)),
            }
            match p.pointer("/attributes/_JAW").and_then(Value::as_u64) {
                Some(a) => {
                    let (v, comps) = read_accessor(c, a as usize, limits)?;
                    if comps != 1 || v.len() != nv {
                        return Err(Refusal::Json("_JAW has the wrong length".into()));
                    }
                    s.jaw.extend(v.iter().map(|x| x.clamp(0.0, 1.0)));
                }
                None => s.jaw.extend(std::iter::repeat_n(0.0, nv)),
            }
            s.positions.extend(pts);
            let flip = joint_mats.is_none() && node_world.determinant() < 0.0;
            for t in idxs.chunks_exact(3) {
                if flip {
                    s.indices
                        .extend_from_slice(&[t[0] + base_i, t[2] + base_i, t[1] + base_i]);
                } else {
                    s.indices
                        .extend_from_slice(&[t[0] + base_i, t[1] + base_i, t[2] + base_i]);
                }
            }
            let label = [mat_name.as_str(), mesh_name, node_name]
                .iter()
                .find(|n| !n.is_empty())
                .map_or_else(|| format!("mesh {mi}.{pi}"), |n| n.to_string());
            s.parts.push(PartInfo {
                name: label,
                kind,
                triangles: idxs.len() / 3,
                why,
                first_vertex: base_i as usize,
                vertices: nv,
            });
        }
    }
    if s.indices.is_empty() {
        return Err(Refusal::NoMesh);
    }
    if s.positions.iter().any(|p| !p.is_finite()) {
        return Err(Refusal::Json(
            "a vertex position is not a finite number".into(),
        ));
    }
    Ok(s)
}
