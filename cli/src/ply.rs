//! PLY meshes (ASCII, binary little and big endian) through `ply-rs-bw`:
//! vertex positions and faces; normals, colours and other elements are
//! read past. Polygons are split into triangle fans.

use glam::Vec3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{DefaultElement, Property, PropertyAccess, PropertyAccessResult};
use psurf_core::geometry::Shape;
use std::path::Path;

#[derive(Default)]
struct Vertex {
    p: [f64; 3],
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return PropertyAccessResult::Ignored,
        };
        match scalar(&property) {
            Some(v) => {
                self.p[k] = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::Ignored,
        }
    }
}

/// A face's vertex indices; `None` where one is negative.
#[derive(Default)]
struct Face {
    indices: Option<Vec<u64>>,
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Face::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if name != "vertex_indices" && name != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        fn all<T: Copy>(v: &[T], f: impl Fn(T) -> i64) -> Option<Vec<u64>> {
            v.iter().map(|&x| u64::try_from(f(x)).ok()).collect()
        }
        self.indices = match &property {
            Property::ListChar(v) => all(v, i64::from),
            Property::ListUChar(v) => all(v, i64::from),
            Property::ListShort(v) => all(v, i64::from),
            Property::ListUShort(v) => all(v, i64::from),
            Property::ListInt(v) => all(v, i64::from),
            Property::ListUInt(v) => all(v, i64::from),
            _ => return PropertyAccessResult::Ignored,
        };
        PropertyAccessResult::Set
    }
}

/// The triangles of the PLY file at `path` (`name` as the scene gives it),
/// or what was expected and what was found.
pub(crate) fn read_ply(path: &Path, name: &str) -> Result<Vec<Shape>, (String, String)> {
    let shown = path.display();
    let bad = |why: String| ("a valid PLY file".to_owned(), format!("\"{name}\": {why}"));
    let file = std::fs::File::open(path).map_err(|e| {
        (
            "a readable PLY file".to_owned(),
            format!("\"{name}\", which cannot be read ({shown}: {e})"),
        )
    })?;
    let mut reader = Reader::new(std::io::BufReader::new(file));
    let vertex_parser = Parser::<Vertex>::new();
    let face_parser = Parser::<Face>::new();
    let other_parser = Parser::<DefaultElement>::new();
    let header = vertex_parser
        .read_header(&mut reader)
        .map_err(|e| bad(format!("a malformed header ({e})")))?;
    let (mut vertices, mut faces) = (None, None);
    for element in header.elements.values() {
        match element.name.as_str() {
            "vertex" => {
                vertices = Some(
                    vertex_parser
                        .read_payload_for_element(&mut reader, element, &header)
                        .map_err(|e| bad(format!("unreadable vertices ({e})")))?,
                )
            }
            "face" => {
                faces = Some(
                    face_parser
                        .read_payload_for_element(&mut reader, element, &header)
                        .map_err(|e| bad(format!("unreadable faces ({e})")))?,
                )
            }
            other => {
                other_parser
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| bad(format!("an unreadable element \"{other}\" ({e})")))?;
            }
        }
    }
    let vertices = vertices.ok_or_else(|| bad("no vertex element".to_owned()))?;
    let faces = faces.ok_or_else(|| bad("no face element".to_owned()))?;
    let mut points = Vec::with_capacity(vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let p = Vec3::new(v.p[0] as f32, v.p[1] as f32, v.p[2] as f32);
        if !p.is_finite() {
            return Err(bad(format!("vertex {i} is not finite in f32 ({:?})", v.p)));
        }
        points.push(p);
    }
    let mut triangles = Vec::with_capacity(faces.len());
    for (fi, f) in faces.iter().enumerate() {
        let idx = f
            .indices
            .as_ref()
            .ok_or_else(|| bad(format!("face {fi} has no vertex_indices, or a negative one")))?;
        let at = |k: usize| {
            points.get(idx[k] as usize).copied().ok_or_else(|| {
                bad(format!(
                    "face {fi} indexes vertex {}, past the {} vertices",
                    idx[k],
                    points.len()
                ))
            })
        };
        for k in 1..idx.len().saturating_sub(1) {
            let shape = Shape::Triangle {
                p: [at(0)?, at(k)?, at(k + 1)?],
            };
            if shape.area() > 0.0 {
                triangles.push(shape);
            }
        }
    }
    if triangles.is_empty() {
        return Err((
            "a PLY file with at least one non-degenerate triangle".to_owned(),
            format!("\"{name}\" with none"),
        ));
    }
    Ok(triangles)
}
