//! The commands that read and write files without rendering: `scenes`,
//! `convert`, `error` and `merge`.

use crate::*;

/// `psurf scenes`: the built-in scenes, or one's JSON (`dump`).
pub fn scenes(dump: Option<String>) -> Result<(), Failure> {
    let Some(name) = dump else {
        for (name, about, _) in BUILTIN {
            println!("builtin:{name:<13} {about}");
        }
        println!(
            "builtin:{:<13} {} (generated: `psurf convert` writes it out)",
            psurf::furnished::NAME,
            psurf::furnished::ABOUT
        );
        return Ok(());
    };
    let name = name.strip_prefix("builtin:").unwrap_or(&name);
    let text = scene_file::builtin_text(name).ok_or_else(|| {
        bad(format!(
            "no built-in scene named \"{name}\"; expected one of {}",
            BUILTIN.iter().map(|(n, _, _)| *n).collect::<Vec<_>>().join(", ")
        ))
    })?;
    print!("{text}");
    Ok(())
}

/// `psurf convert`: a scene as JSON or Mitsuba XML, by `out`'s extension.
pub fn convert(scene: &str, out: &std::path::Path, approximate: bool) -> Result<(), Failure> {
    if !matches!(
        out.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("json" | "xml")
    ) {
        return Err(bad(format!(
            "--out: expected a file name ending in .json or .xml, found {}",
            out.display()
        )));
    }
    let loaded = load_scene(scene, approximate)?;
    let files = psurf::convert::write(&loaded, out).map_err(|e| Failure(1, e.to_string()))?;
    for f in files {
        println!("wrote:      {}", f.display());
    }
    Ok(())
}

/// `psurf error`: an image's error against a reference.
pub fn error(image: &std::path::Path, reference: &std::path::Path) -> Result<(), Failure> {
    let img = read_exr(image).map_err(|e| bad(format!("IMAGE: {e}")))?;
    let r = read_image_of_size(
        reference,
        "REFERENCE",
        (img.width, img.height),
        &format!("{} is", image.display()),
    )?;
    let e = psurf::output::error_against(&img, &r);
    println!(
        "relMSE {:.6e} MSE {:.6e} mean {:.6} reference {:.6} top0.1% {:.4}",
        e.rel_mse, e.mse, e.mean, e.reference_mean, e.top_share
    );
    Ok(())
}

/// `psurf merge`: renders of disjoint pass ranges into one image.
pub fn merge_renders(out: &std::path::Path, inputs: &[PathBuf], png: Option<PathBuf>) -> Result<(), Failure> {
    let mut read = Vec::new();
    for p in inputs {
        let (img, rec) = read_exr_with_record(p).map_err(bad)?;
        read.push((p.clone(), img, rec));
    }
    let (img, rec) = merge(&read).map_err(bad)?;
    write_exr(out, &img, Some(&rec)).map_err(|e| Failure(1, e.to_string()))?;
    println!(
        "merged:     {} inputs, {} passes, {} spp, {} photon paths",
        inputs.len(),
        rec.pass_count(),
        rec.spp,
        rec.photon_paths
    );
    println!("wrote:      {}", out.display());
    if let Some(png) = png {
        write_png(&png, &img, 0.0).map_err(|e| Failure(1, e.to_string()))?;
        println!("wrote:      {}", png.display());
    }
    Ok(())
}
