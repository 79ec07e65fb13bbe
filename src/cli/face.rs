//! `characters`, `still`, `sheet`, `export`: looking at the cast.

use super::{parse_expression, Resolution};
use anyhow::Context;
use std::path::Path;
use studio::{cast, HeadMotion, Studio};

pub(super) fn characters() -> anyhow::Result<()> {
    for (id, name) in cast::list() {
        match cast::load_mesh(&id) {
            Ok((_, mesh, _)) => println!("{id}\t{name}\t{}", mesh.triangle_count()),
            Err(e) => println!("{id}\t{name}\tunavailable: {e:#}"),
        }
    }
    Ok(())
}

pub(super) fn still(
    character: &str,
    expression: &str,
    size: Resolution,
    out: &Path,
) -> anyhow::Result<()> {
    let spec = parse_expression(expression)?;
    let head = cast::load(character)?;
    let mut st = Studio::new(&head, size.width, size.height, 4, studio::default_threads())?;
    let frame = st.still(&facerig::FacePose::expression(spec), HeadMotion::default())?;
    studio::png_io::write(&frame, out)?;
    println!(
        "wrote {} ({}x{}, {} {:.2})",
        out.display(),
        size.width,
        size.height,
        spec.expression,
        spec.intensity
    );
    Ok(())
}

pub(super) fn sheet(character: &str, out: &Path) -> anyhow::Result<()> {
    let head = cast::load(character)?;
    let sheet = studio::contact_sheet(&head, 320, 300)?;
    studio::png_io::write(&sheet, out)?;
    println!("wrote {} ({}x{})", out.display(), sheet.width, sheet.height);
    Ok(())
}

pub(super) fn export(character: &str, out: &Path) -> anyhow::Result<()> {
    let (name, mesh, _) = cast::load_mesh(character)?;
    let bytes = studio::gltf_io::export_glb(&mesh, &name);
    studio::atomic::write(out, &bytes).context("writing the GLB")?;
    println!(
        "wrote {} ({} triangles, {} bytes)",
        out.display(),
        mesh.triangle_count(),
        bytes.len()
    );
    Ok(())
}
