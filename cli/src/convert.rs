//! `psurf convert`: a loaded scene written as psurf's JSON or as Mitsuba 3
//! XML (docs/cli.md, "Converting scenes"). Triangles go to OBJ files beside
//! the output, one per light and one per surface albedo; numbers are
//! written in their shortest form that reads back to the same f32.

use crate::output::{OutputError, write_text};
use crate::scene_file::LoadedScene;
use glam::Vec3;
use psurf_core::geometry::Shape;
use psurf_core::light::Light;
use psurf_core::phase::Phase;
use psurf_core::scene::Material;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How much larger the medium's cube is in the XML than psurf's box, so
/// that surfaces on the box's faces (a room's walls) lie inside Mitsuba's
/// medium instead of coinciding with its boundary.
pub const XML_BOX_MARGIN: f32 = 1e-4;

/// Why a scene could not be converted.
#[derive(Debug)]
pub enum ConvertError {
    /// `--out` names neither a `.json` nor an `.xml` file.
    Extension {
        /// The path given.
        path: PathBuf,
    },
    /// An area light made of spheres and other shapes, which neither format
    /// can state as one light.
    MixedLight {
        /// The light's index.
        light: usize,
        /// The format (`JSON`, `XML`).
        format: &'static str,
    },
    /// A file could not be written.
    Output(OutputError),
}

impl std::fmt::Display for ConvertError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConvertError::Extension { path } => write!(
                f,
                "--out: expected a file name ending in .json or .xml, found {}",
                path.display()
            ),
            ConvertError::MixedLight { light, format } => write!(
                f,
                "light {light}: an area light of spheres and other shapes has no {format} form"
            ),
            ConvertError::Output(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ConvertError {}

impl From<OutputError> for ConvertError {
    fn from(e: OutputError) -> Self {
        ConvertError::Output(e)
    }
}

/// Writes `loaded` to `out` (`.json` or `.xml`); returns every file written.
pub fn write(loaded: &LoadedScene, out: &Path) -> Result<Vec<PathBuf>, ConvertError> {
    match out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("json") => to_json(loaded, out),
        Some("xml") => to_xml(loaded, out),
        _ => Err(ConvertError::Extension {
            path: out.to_path_buf(),
        }),
    }
}

fn v3(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

fn csv(v: Vec3) -> String {
    format!("{}, {}, {}", v.x, v.y, v.z)
}

/// A spot's half-angle in degrees from 1 - its cosine, 2 asin(sqrt((1 - cos) / 2))
/// (exact for narrow cones).
fn half_angle_deg(one_minus_cos: f32) -> f32 {
    (2.0 * (0.5 * one_minus_cos as f64).sqrt().asin()).to_degrees() as f32
}

/// The decimal of fewest digits near `x` whose image under `f` is `want`
/// bit for bit (so that 60 is written for a 60-degree camera, not
/// 60.000004), else `x`.
fn shortest(x: f32, want: f32, f: impl Fn(f32) -> Option<f32>) -> f32 {
    for digits in 1..=9 {
        if let Ok(y) = format!("{:.*e}", digits - 1, x).parse::<f32>()
            && f(y).is_some_and(|v| v.to_bits() == want.to_bits())
        {
            return y;
        }
    }
    x
}

/// A spot's half-angle in degrees, as [`shortest`] writes it.
fn spot_deg(one_minus_cos: f32) -> f32 {
    shortest(half_angle_deg(one_minus_cos), one_minus_cos, |y| {
        match Light::spot(Vec3::ZERO, Vec3::Z, Vec3::ONE, y.to_radians()) {
            Light::Spot { one_minus_cos_cone, .. } => Some(one_minus_cos_cone),
            _ => None,
        }
    })
}

/// The triangles of shapes (quads split in two); `None` for a sphere.
fn triangles(shapes: &[Shape]) -> Option<Vec<[Vec3; 3]>> {
    let mut out = Vec::new();
    for s in shapes {
        match *s {
            Shape::Triangle { p } => out.push(p),
            Shape::Quad { corner, edge_u, edge_v } => {
                out.push([corner, corner + edge_u, corner + edge_u + edge_v]);
                out.push([corner, corner + edge_u + edge_v, corner + edge_v]);
            }
            Shape::Sphere { .. } => return None,
        }
    }
    Some(out)
}

/// Writes an OBJ of `tris` next to `out`, named `out`'s stem + `suffix`;
/// returns its file name (relative to `out`'s folder) and path.
fn write_obj(out: &Path, suffix: &str, tris: &[[Vec3; 3]]) -> Result<(String, PathBuf), OutputError> {
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    let name = format!("{stem}.{suffix}.obj");
    let path = out.with_file_name(&name);
    let mut text = String::new();
    for t in tris {
        for p in t {
            let _ = writeln!(text, "v {} {} {}", p.x, p.y, p.z);
        }
    }
    for k in 0..tris.len() {
        let _ = writeln!(text, "f {} {} {}", 3 * k + 1, 3 * k + 2, 3 * k + 3);
    }
    write_text(&path, &text)?;
    Ok((name, path))
}

/// Triangle surfaces grouped by albedo, in first-seen order.
fn triangle_groups(loaded: &LoadedScene) -> Vec<(Vec3, Vec<[Vec3; 3]>)> {
    let mut groups: Vec<(Vec3, Vec<[Vec3; 3]>)> = Vec::new();
    for prim in &loaded.scene.surfaces {
        if let (Shape::Triangle { p }, Material::Diffuse(a)) = (prim.shape, prim.material) {
            match groups.iter_mut().find(|(b, _)| *b == a) {
                Some((_, t)) => t.push(p),
                None => groups.push((a, vec![p])),
            }
        }
    }
    groups
}

fn to_json(loaded: &LoadedScene, out: &Path) -> Result<Vec<PathBuf>, ConvertError> {
    let s = &loaded.scene;
    let mut files = Vec::new();
    let mut j = String::from("{\n  \"version\": 1,\n");
    let c = &s.camera;
    let _ = write!(
        j,
        "  \"camera\": {{\n    \"position\": {},\n    \"look_at\": {},\n    \"up\": {},\n    \"fov_deg\": {},\n    \"resolution\": [{}, {}]\n  }},\n",
        v3(c.position),
        v3(c.look_at_and_up().0),
        v3(c.look_at_and_up().1),
        c.fov_deg(),
        c.width,
        c.height
    );
    let hints = loaded.render;
    if hints.max_bounces.is_some() || hints.spp.is_some() {
        let mut parts = Vec::new();
        if let Some(b) = hints.max_bounces {
            parts.push(format!("\"max_bounces\": {b}"));
        }
        if let Some(n) = hints.spp {
            parts.push(format!("\"spp\": {n}"));
        }
        let _ = writeln!(j, "  \"render\": {{ {} }},", parts.join(", "));
    }
    if let Some(m) = &s.medium {
        let phase = match m.phase {
            Phase::Isotropic => "{ \"type\": \"isotropic\" }".to_owned(),
            Phase::HenyeyGreenstein { g } => format!("{{ \"type\": \"hg\", \"g\": {g} }}"),
        };
        let _ = write!(
            j,
            "  \"medium\": {{\n    \"sigma_s\": {},\n    \"sigma_a\": {},\n    \"phase\": {phase}",
            v3(m.sigma_s),
            v3(m.sigma_a)
        );
        if let Some(b) = m.bounds {
            let _ = write!(
                j,
                ",\n    \"bounds\": {{ \"min\": {}, \"max\": {} }}",
                v3(b.min),
                v3(b.max)
            );
        }
        j.push_str("\n  },\n");
    }
    let mut lights = Vec::new();
    for (i, l) in s.lights.iter().enumerate() {
        lights.push(match l {
            Light::Point { position, intensity } => format!(
                "{{ \"type\": \"point\", \"position\": {}, \"intensity\": {} }}",
                v3(*position),
                v3(*intensity)
            ),
            Light::Spot {
                position,
                direction,
                intensity,
                one_minus_cos_cone,
                ..
            } => format!(
                "{{ \"type\": \"spot\", \"position\": {}, \"direction\": {}, \"intensity\": {}, \"cone_deg\": {} }}",
                v3(*position),
                v3(*direction),
                v3(*intensity),
                spot_deg(*one_minus_cos_cone)
            ),
            Light::Area(a) => match a.shapes.as_slice() {
                [Shape::Quad { corner, edge_u, edge_v }] => format!(
                    "{{ \"type\": \"quad\", \"corner\": {}, \"edge_u\": {}, \"edge_v\": {}, \"radiance\": {} }}",
                    v3(*corner),
                    v3(*edge_u),
                    v3(*edge_v),
                    v3(a.radiance)
                ),
                [Shape::Sphere { center, radius }] => format!(
                    "{{ \"type\": \"sphere\", \"center\": {}, \"radius\": {radius}, \"radiance\": {} }}",
                    v3(*center),
                    v3(a.radiance)
                ),
                shapes => {
                    let tris = triangles(shapes).ok_or(ConvertError::MixedLight {
                        light: i,
                        format: "JSON",
                    })?;
                    let (name, path) = write_obj(out, &format!("light{i}"), &tris)?;
                    files.push(path);
                    format!(
                        "{{ \"type\": \"mesh\", \"file\": \"{name}\", \"radiance\": {} }}",
                        v3(a.radiance)
                    )
                }
            },
        });
    }
    let _ = write!(j, "  \"lights\": [\n    {}\n  ],\n", lights.join(",\n    "));
    let mut surfaces = Vec::new();
    for prim in &s.surfaces {
        let Material::Diffuse(a) = prim.material else { continue };
        match prim.shape {
            Shape::Quad { corner, edge_u, edge_v } => surfaces.push(format!(
                "{{ \"type\": \"quad\", \"corner\": {}, \"edge_u\": {}, \"edge_v\": {}, \"albedo\": {} }}",
                v3(corner),
                v3(edge_u),
                v3(edge_v),
                v3(a)
            )),
            Shape::Sphere { center, radius } => surfaces.push(format!(
                "{{ \"type\": \"sphere\", \"center\": {}, \"radius\": {radius}, \"albedo\": {} }}",
                v3(center),
                v3(a)
            )),
            Shape::Triangle { .. } => {}
        }
    }
    for (k, (albedo, tris)) in triangle_groups(loaded).into_iter().enumerate() {
        let (name, path) = write_obj(out, &format!("mesh{k}"), &tris)?;
        files.push(path);
        surfaces.push(format!(
            "{{ \"type\": \"mesh\", \"file\": \"{name}\", \"albedo\": {} }}",
            v3(albedo)
        ));
    }
    let _ = write!(j, "  \"surfaces\": [\n    {}\n  ]\n}}\n", surfaces.join(",\n    "));
    if surfaces.is_empty() {
        j = j.replace("  \"surfaces\": [\n    \n  ]\n", "  \"surfaces\": []\n");
    }
    write_text(out, &j)?;
    files.insert(0, out.to_path_buf());
    Ok(files)
}

/// Mitsuba's rectangle to_world for a parallelogram: columns edge_u / 2,
/// edge_v / 2, the unit front normal and the centre, written row by row.
/// In f64, where corner = centre - edge_u / 2 - edge_v / 2 is exact, so the
/// quad reads back bit for bit.
fn rect_matrix(corner: Vec3, eu: Vec3, ev: Vec3) -> String {
    let (corner, eu, ev) = (corner.as_dvec3(), eu.as_dvec3(), ev.as_dvec3());
    let c = corner + 0.5 * (eu + ev);
    let n = eu.cross(ev).normalize();
    let (a, b) = (0.5 * eu, 0.5 * ev);
    let rows = [
        [a.x, b.x, n.x, c.x],
        [a.y, b.y, n.y, c.y],
        [a.z, b.z, n.z, c.z],
        [0.0, 0.0, 0.0, 1.0],
    ];
    rows.iter()
        .map(|r| r.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join("  ")
}

/// A `<shape>` of `kind` with its geometry's elements and `inner` (BSDF, emitter).
fn xml_shape(kind: &str, geometry: &str, inner: &str) -> String {
    format!("    <shape type=\"{kind}\">\n        {geometry}\n        {inner}\n    </shape>\n")
}

fn rect_xml(corner: Vec3, eu: Vec3, ev: Vec3) -> String {
    format!(
        "<transform name=\"to_world\"><matrix value=\"{}\"/></transform>",
        rect_matrix(corner, eu, ev)
    )
}

fn sphere_xml(center: Vec3, radius: f32) -> String {
    format!(
        "<point name=\"center\" value=\"{}\"/>\n        <float name=\"radius\" value=\"{radius}\"/>",
        csv(center)
    )
}

fn obj_xml(name: &str) -> String {
    format!("<string name=\"filename\" value=\"{name}\"/>\n        <boolean name=\"face_normals\" value=\"true\"/>")
}

fn to_xml(loaded: &LoadedScene, out: &Path) -> Result<Vec<PathBuf>, ConvertError> {
    let s = &loaded.scene;
    let mut files = Vec::new();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    let _ = writeln!(
        x,
        "<!-- Converted by psurf from {} -->",
        loaded.name.replace("--", "- -")
    );
    x.push_str("<scene version=\"3.0.0\">\n");
    let hints = loaded.render;
    x.push_str("    <integrator type=\"volpath\">\n");
    if let Some(b) = hints.max_bounces {
        let _ = writeln!(x, "        <integer name=\"max_depth\" value=\"{}\"/>", b + 1);
    }
    x.push_str("    </integrator>\n");
    let c = &s.camera;
    let camera_in_medium = s.medium.as_ref().is_some_and(|m| match m.bounds {
        None => true,
        Some(b) => c.position.cmpgt(b.min).all() && c.position.cmplt(b.max).all(),
    });
    if let Some(m) = &s.medium {
        let st = m.sigma_s + m.sigma_a;
        let albedo = Vec3::select(st.cmpgt(Vec3::ZERO), m.sigma_s / st, Vec3::ZERO);
        x.push_str("    <medium type=\"homogeneous\" id=\"medium\">\n");
        let _ = writeln!(x, "        <rgb name=\"sigma_t\" value=\"{}\"/>", csv(st));
        let _ = writeln!(x, "        <rgb name=\"albedo\" value=\"{}\"/>", csv(albedo));
        match m.phase {
            Phase::Isotropic => x.push_str("        <phase type=\"isotropic\"/>\n"),
            Phase::HenyeyGreenstein { g } => {
                let _ = writeln!(
                    x,
                    "        <phase type=\"hg\"><float name=\"g\" value=\"{g}\"/></phase>"
                );
            }
        }
        x.push_str("    </medium>\n");
    }
    x.push_str("    <sensor type=\"perspective\">\n");
    let _ = writeln!(x, "        <float name=\"fov\" value=\"{}\"/>", c.fov_deg());
    x.push_str("        <string name=\"fov_axis\" value=\"y\"/>\n");
    x.push_str("        <float name=\"near_clip\" value=\"1e-6\"/>\n");
    let _ = writeln!(
        x,
        "        <transform name=\"to_world\"><lookat origin=\"{}\" target=\"{}\" up=\"{}\"/></transform>",
        csv(c.position),
        csv(c.look_at_and_up().0),
        csv(c.look_at_and_up().1)
    );
    if camera_in_medium {
        x.push_str("        <ref name=\"medium\" id=\"medium\"/>\n");
    }
    let _ = writeln!(
        x,
        "        <film type=\"hdrfilm\">\n            <integer name=\"width\" value=\"{}\"/>\n            <integer name=\"height\" value=\"{}\"/>\n            <rfilter type=\"box\"/>\n        </film>",
        c.width, c.height
    );
    if let Some(n) = hints.spp {
        let _ = writeln!(
            x,
            "        <sampler type=\"independent\"><integer name=\"sample_count\" value=\"{n}\"/></sampler>"
        );
    }
    x.push_str("    </sensor>\n");
    if let Some(b) = s.medium.as_ref().and_then(|m| m.bounds) {
        let center = 0.5 * (b.min + b.max);
        let half = 0.5 * (b.max - b.min) * (1.0 + XML_BOX_MARGIN);
        let _ = writeln!(
            x,
            "    <shape type=\"cube\">\n        <transform name=\"to_world\"><scale value=\"{}\"/><translate value=\"{}\"/></transform>\n        <bsdf type=\"null\"/>\n        <ref name=\"interior\" id=\"medium\"/>\n    </shape>",
            csv(half),
            csv(center)
        );
    }
    let black = "<bsdf type=\"twosided\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf></bsdf>";
    let diffuse = |a: Vec3| {
        format!(
            "<bsdf type=\"twosided\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"{}\"/></bsdf></bsdf>",
            csv(a)
        )
    };
    for (i, l) in s.lights.iter().enumerate() {
        match l {
            Light::Point { position, intensity } => {
                let _ = writeln!(
                    x,
                    "    <emitter type=\"point\">\n        <point name=\"position\" value=\"{}\"/>\n        <rgb name=\"intensity\" value=\"{}\"/>\n    </emitter>",
                    csv(*position),
                    csv(*intensity)
                );
            }
            Light::Spot {
                position,
                direction,
                intensity,
                one_minus_cos_cone,
                ..
            } => {
                let half = spot_deg(*one_minus_cos_cone);
                let up = if direction.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
                let _ = writeln!(
                    x,
                    "    <emitter type=\"spot\">\n        <transform name=\"to_world\"><lookat origin=\"{}\" target=\"{}\" up=\"{}\"/></transform>\n        <rgb name=\"intensity\" value=\"{}\"/>\n        <float name=\"cutoff_angle\" value=\"{half}\"/>\n        <float name=\"beam_width\" value=\"{half}\"/>\n    </emitter>",
                    csv(*position),
                    csv(*position + *direction),
                    csv(up),
                    csv(*intensity)
                );
            }
            Light::Area(a) => {
                // Black, as psurf's emitters are where they do not emit.
                let inner = format!(
                    "{black}\n        <emitter type=\"area\"><rgb name=\"radiance\" value=\"{}\"/></emitter>",
                    csv(a.radiance)
                );
                match a.shapes.as_slice() {
                    [Shape::Quad { corner, edge_u, edge_v }] => {
                        x += &xml_shape("rectangle", &rect_xml(*corner, *edge_u, *edge_v), &inner);
                    }
                    [Shape::Sphere { center, radius }] => {
                        x += &xml_shape("sphere", &sphere_xml(*center, *radius), &inner);
                    }
                    shapes => {
                        let tris = triangles(shapes).ok_or(ConvertError::MixedLight {
                            light: i,
                            format: "XML",
                        })?;
                        let (name, path) = write_obj(out, &format!("light{i}"), &tris)?;
                        files.push(path);
                        x += &xml_shape("obj", &obj_xml(&name), &inner);
                    }
                }
            }
        }
    }
    for prim in &s.surfaces {
        let Material::Diffuse(a) = prim.material else { continue };
        match prim.shape {
            Shape::Quad { corner, edge_u, edge_v } => {
                x += &xml_shape("rectangle", &rect_xml(corner, edge_u, edge_v), &diffuse(a));
            }
            Shape::Sphere { center, radius } => {
                x += &xml_shape("sphere", &sphere_xml(center, radius), &diffuse(a));
            }
            Shape::Triangle { .. } => {}
        }
    }
    for (k, (albedo, tris)) in triangle_groups(loaded).into_iter().enumerate() {
        let (name, path) = write_obj(out, &format!("mesh{k}"), &tris)?;
        files.push(path);
        x += &xml_shape("obj", &obj_xml(&name), &diffuse(albedo));
    }
    x.push_str("</scene>\n");
    write_text(out, &x)?;
    files.insert(0, out.to_path_buf());
    Ok(files)
}
