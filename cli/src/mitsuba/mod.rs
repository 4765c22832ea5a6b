//! Mitsuba 3 scene files (`.xml`): the subset psurf renders, read into the
//! same [`Scene`] as psurf's JSON (docs/cli.md, "Mitsuba 3 scenes").
//!
//! Every element and property psurf cannot render is named with its file,
//! line and column and what psurf supports instead; nothing is guessed.
//! References (`<ref id>`) may point to BSDFs and media defined anywhere at
//! the top level of the file or of a file it includes before the reference.

use crate::json::SceneError;
use crate::scene_file::{LoadedScene, RenderHints, read_obj};
use glam::{DVec3, Vec3};
use psurf_core::camera::Camera;
use psurf_core::geometry::{Aabb, Shape};
use psurf_core::light::{AreaLight, Light};
use psurf_core::medium::Medium;
use psurf_core::scene::{Material, Primitive, Scene};
use roxmltree::{Document, Node};

mod materials;
mod props;

use materials::{Bsdf, MediumSpec, medium, non_negative_prop, reflectance};
use props::{FileCtx, Props, Value, at, describe};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Triangles of the fan a `disk` becomes (its area is 0.9999 of the disk's).
pub const DISK_SEGMENTS: usize = 256;

/// The largest `near_clip` accepted without a warning: psurf's camera has
/// none, and Mitsuba's default of 0.01 leaves out the first 1 cm of fog.
pub const NEAR_CLIP_MAX: f64 = 1e-3;

/// Loads the Mitsuba 3 scene file at `spec`.
pub fn load(spec: &str, approximate: bool) -> Result<LoadedScene, SceneError> {
    let (text, dir) = crate::scene_file::read_scene_text(spec)?;
    load_str_with(spec, &text, &dir, approximate)
}

/// Loads a Mitsuba 3 scene from its text; relative file names (meshes,
/// includes) resolve against `dir`.
pub fn load_str(file: &str, text: &str, dir: &Path) -> Result<LoadedScene, SceneError> {
    load_str_with(file, text, dir, false)
}

/// [`load_str`]; with `approximate`, what psurf cannot render gets a
/// documented stand-in and a warning instead of an error (docs/cli.md,
/// "--approximate").
pub fn load_str_with(file: &str, text: &str, dir: &Path, approximate: bool) -> Result<LoadedScene, SceneError> {
    let mut b = Builder {
        approximate,
        ..Builder::default()
    };
    let canonical = std::fs::canonicalize(Path::new(file)).unwrap_or_else(|_| PathBuf::from(file));
    b.stack.push(canonical);
    b.file(file, text, dir, true)?;
    b.finish(file)
}

/// The scene as it is read.
#[derive(Default)]
struct Builder {
    /// Canonical paths of the files being read (include cycles).
    stack: Vec<PathBuf>,
    bsdfs: HashMap<String, Bsdf>,
    media: HashMap<String, MediumSpec>,
    camera: Option<Camera>,
    camera_medium: Option<String>,
    /// The medium, its id and its box.
    medium: Option<(MediumSpec, String, Option<Aabb>)>,
    lights: Vec<Light>,
    surfaces: Vec<Primitive>,
    warnings: Vec<String>,
    warned_one_sided: bool,
    render: RenderHints,
    anonymous: usize,
    /// `--approximate`.
    approximate: bool,
}

impl Builder {
    /// Reads one file (the scene or an include).
    fn file(&mut self, name: &str, text: &str, dir: &Path, top: bool) -> Result<(), SceneError> {
        let opts = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        let doc = Document::parse_with_options(text, opts).map_err(|e| {
            let p = e.pos();
            SceneError {
                file: format!("{name}:{}:{}", p.row, p.col),
                path: String::new(),
                found: format!("malformed XML ({e})"),
                expected: "a well-formed Mitsuba 3 XML file".to_owned(),
            }
        })?;
        let root = doc.root_element();
        let mut cx = FileCtx {
            name,
            doc: &doc,
            dir,
            defaults: HashMap::new(),
            approximate: self.approximate,
            notes: Default::default(),
        };
        if root.tag_name().name() != "scene" {
            return Err(cx.error(root, "a <scene> element at the top", describe(root)));
        }
        if top {
            match root.attribute("version") {
                Some(v) if v.starts_with("3.") || v.starts_with("2.") => {}
                Some(v) => {
                    return Err(cx.error(
                        root,
                        "<scene version=\"3.x.y\"> (Mitsuba 3)",
                        format!("version \"{v}\""),
                    ));
                }
                None => return Err(cx.error(root, "<scene version=\"3.x.y\">", "no version")),
            }
        }
        let children: Vec<Node> = root.children().filter(Node::is_element).collect();
        // Defaults first, then definitions (so references may come before
        // them in the file), then everything else in order.
        for &c in &children {
            if c.tag_name().name() == "default" {
                let key = cx.req_attr(c, "name")?;
                let value = cx.req_attr(c, "value")?;
                cx.defaults.entry(key).or_insert(value);
            }
        }
        for &c in &children {
            match c.tag_name().name() {
                "bsdf" | "medium" if c.attribute("id").is_some() => self.definition(&cx, c)?,
                "include" => self.include(&cx, c)?,
                _ => {}
            }
        }
        for &c in &children {
            match c.tag_name().name() {
                "default" | "include" => {}
                "bsdf" | "medium" if c.attribute("id").is_some() => {}
                "integrator" => self.integrator(&cx, c)?,
                "sensor" => self.sensor(&cx, c)?,
                "shape" => self.shape(&cx, c)?,
                "emitter" => self.emitter(&cx, c)?,
                "bsdf" | "medium" => {
                    return Err(cx.error(c, format!("an `id` on a top-level {}", describe(c)), "none"));
                }
                "texture" | "volume" | "spectrum" => {
                    cx.stand_in(c, "constant colours (<rgb>, <spectrum value=\"v\">)", "dropped")?;
                }
                _ => {
                    cx.stand_in(
                        c,
                        "default, include, integrator, sensor, shape, emitter, bsdf, medium",
                        "dropped",
                    )?;
                }
            }
        }
        self.warnings.extend(cx.notes.take());
        Ok(())
    }

    fn include(&mut self, cx: &FileCtx, node: Node) -> Result<(), SceneError> {
        let name = cx.req_attr(node, "filename")?;
        let path = cx.dir.join(&name);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            cx.error(
                node,
                "a readable file to include",
                format!("\"{name}\" ({}: {e})", path.display()),
            )
        })?;
        let canonical = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.stack.contains(&canonical) {
            return Err(cx.error(
                node,
                "an include that does not include itself",
                format!("\"{name}\", which is already being read (an include cycle)"),
            ));
        }
        let dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        self.stack.push(canonical);
        let shown = path.display().to_string();
        let r = self.file(&shown, &text, &dir, false);
        self.stack.pop();
        r
    }

    /// A top-level `<bsdf id>` or `<medium id>`.
    fn definition(&mut self, cx: &FileCtx, node: Node) -> Result<(), SceneError> {
        let id = cx.req_attr(node, "id")?;
        match node.tag_name().name() {
            "bsdf" => {
                let b = self.bsdf(cx, node)?;
                self.bsdfs.insert(id, b);
            }
            _ => {
                let m = medium(cx, node)?;
                self.media.insert(id, m);
            }
        }
        Ok(())
    }

    fn bsdf(&mut self, cx: &FileCtx, node: Node) -> Result<Bsdf, SceneError> {
        let ty = cx.req_attr(node, "type")?;
        let mut p = Props::read(cx, node)?;
        const SUPPORTED: &str = "<bsdf type=\"diffuse\">, \"twosided\" or \"null\"";
        let b = match ty.as_str() {
            "diffuse" => {
                self.warn_one_sided(cx, node);
                Bsdf::Diffuse(reflectance(cx, &mut p)?)
            }
            "twosided" => {
                let inner = p.take_objects();
                let [(Value::Object, n, _)] = inner.as_slice() else {
                    return Err(cx.error(node, "one nested <bsdf type=\"diffuse\">", "something else"));
                };
                let n = *n;
                if n.tag_name().name() != "bsdf" {
                    return Err(cx.unsupported(n, "<bsdf type=\"diffuse\"> inside twosided"));
                }
                if cx.attr(n, "type")?.as_deref() == Some("diffuse") {
                    let mut q = Props::read(cx, n)?;
                    let r = reflectance(cx, &mut q)?;
                    q.done(cx)?;
                    Bsdf::Diffuse(r)
                } else {
                    self.bsdf(cx, n)?
                }
            }
            "null" => Bsdf::Null,
            _ => {
                if !cx.approximate {
                    return Err(cx.unsupported(node, SUPPORTED));
                }
                // A wrapper (mask, bumpmap, blendbsdf, ...) stands in for
                // its first BSDF; any other for a diffuse of its albedo.
                let nested = p
                    .take_objects()
                    .into_iter()
                    .find(|(v, n, _)| matches!(v, Value::Object) && n.tag_name().name() == "bsdf");
                if let Some((_, n, _)) = nested {
                    cx.stand_in(node, SUPPORTED, "its nested BSDF")?;
                    return self.bsdf(cx, n);
                }
                let mut albedo = DVec3::splat(0.5);
                for name in [
                    "reflectance",
                    "diffuse_reflectance",
                    "base_color",
                    "specular_reflectance",
                ] {
                    if let Some((c, _)) = p.color(cx, name)? {
                        albedo = c;
                        break;
                    }
                }
                let albedo = albedo.clamp(DVec3::ZERO, DVec3::ONE).as_vec3();
                cx.stand_in(node, SUPPORTED, &format!("diffuse with albedo {albedo}"))?;
                return Ok(Bsdf::Diffuse(albedo));
            }
        };
        p.done(cx)?;
        Ok(b)
    }

    fn warn_one_sided(&mut self, cx: &FileCtx, node: Node) {
        if !self.warned_one_sided {
            self.warned_one_sided = true;
            self.warnings.push(format!(
                "{}: <bsdf type=\"diffuse\"> is one-sided in Mitsuba; psurf's diffuse surfaces are two-sided",
                at(cx.name, cx.doc, node)
            ));
        }
    }

    fn integrator(&mut self, cx: &FileCtx, node: Node) -> Result<(), SceneError> {
        let ty = cx.req_attr(node, "type")?;
        if !matches!(ty.as_str(), "volpath" | "path") {
            return Err(cx.unsupported(node, "<integrator type=\"volpath\"> or \"path\""));
        }
        let mut p = Props::read(cx, node)?;
        if let Some(d) = p.integer(cx, "max_depth")? {
            self.render.max_bounces = Some(match d {
                -1 => {
                    self.warnings.push(format!(
                        "{}: max_depth -1 (unbounded) renders with psurf's largest, {} bounces",
                        at(cx.name, cx.doc, node),
                        crate::scene_file::MAX_BOUNCES
                    ));
                    crate::scene_file::MAX_BOUNCES
                }
                d if (2..=crate::scene_file::MAX_BOUNCES as i64 + 1).contains(&d) => d as u32 - 1,
                _ => {
                    return Err(cx.error(
                        node,
                        format!("max_depth -1 or 2 to {}", crate::scene_file::MAX_BOUNCES + 1),
                        format!("{d}"),
                    ));
                }
            });
        }
        p.ignore(&["rr_depth"]);
        p.done(cx)
    }

    fn sensor(&mut self, cx: &FileCtx, node: Node) -> Result<(), SceneError> {
        if self.camera.is_some() {
            return Err(cx.error(node, "one <sensor>", "a second one"));
        }
        let ty = cx.req_attr(node, "type")?;
        if ty != "perspective" {
            return Err(cx.unsupported(node, "<sensor type=\"perspective\">"));
        }
        let mut p = Props::read(cx, node)?;
        let (m, look) = p.transform_and_look(cx, "to_world")?;
        let fov = p.number(cx, "fov")?.unwrap_or(45.0);
        if !(fov > 0.0 && fov < 180.0) {
            return Err(cx.error(node, "a fov in (0, 180) degrees", format!("{fov}")));
        }
        let axis = p.text(cx, "fov_axis")?;
        if let Some(near) = p.number(cx, "near_clip")?
            && near > NEAR_CLIP_MAX
        {
            self.warnings.push(format!(
                "{}: near_clip {near}: psurf's camera has no near clip and renders the fog from the lens on",
                at(cx.name, cx.doc, node)
            ));
        }
        p.ignore(&[
            "far_clip",
            "focus_distance",
            "principal_point_offset_x",
            "principal_point_offset_y",
        ]);
        let (mut w, mut h) = (768u32, 576u32);
        for (v, n, name) in p.take_objects() {
            match (v, n.tag_name().name()) {
                (Value::Object, "film") => (w, h) = self.film(cx, n)?,
                (Value::Object, "sampler") => {
                    let mut s = Props::read(cx, n)?;
                    if let Some(c) = s.integer(cx, "sample_count")? {
                        if c < 1 || c > u32::MAX as i64 {
                            return Err(cx.error(n, "a sample_count of at least 1", format!("{c}")));
                        }
                        self.render.spp = Some(c as u32);
                    }
                    s.ignore(&["seed", "jitter"]);
                    s.done(cx)?;
                }
                (Value::Object, "medium") => {
                    let id = self.nested_medium(cx, n)?;
                    self.camera_medium = Some(id);
                }
                (Value::Ref(id), _) if name == "medium" => {
                    self.media_ref(cx, n, &id)?;
                    self.camera_medium = Some(id);
                }
                _ => return Err(cx.unsupported(n, "a <film>, <sampler> or <medium> in the sensor")),
            }
        }
        p.done(cx)?;
        let (wf, hf) = (w as f64, h as f64);
        let t = (fov.to_radians() / 2.0).tan();
        let axis_name = axis.as_ref().map_or("x", |(a, _)| a.as_str());
        let tan_y = match axis_name {
            "x" => t * hf / wf,
            "y" => t,
            "diagonal" => t * hf / (wf * wf + hf * hf).sqrt(),
            "smaller" if w <= h => t * hf / wf,
            "smaller" => t,
            "larger" if w >= h => t * hf / wf,
            "larger" => t,
            other => {
                let n = axis.as_ref().map_or(node, |(_, n)| *n);
                return Err(cx.error(n, "fov_axis x, y, diagonal, smaller or larger", format!("\"{other}\"")));
            }
        };
        let vfov = if axis_name == "y" {
            fov as f32
        } else {
            (2.0 * tan_y.atan()).to_degrees() as f32
        };
        if m.determinant() <= 0.0 {
            return Err(cx.error(node, "a sensor to_world that does not mirror", "a mirroring transform"));
        }
        // A lone lookat gives the camera its numbers as written (as psurf's
        // JSON does), so that a scene converted either way reads back the same.
        let [position, target, up] = look.unwrap_or_else(|| {
            let position = m.transform_point3(DVec3::ZERO);
            let forward = m.transform_vector3(DVec3::Z).normalize();
            [position, position + forward, m.transform_vector3(DVec3::Y)]
        });
        let camera = Camera::new(position.as_vec3(), target.as_vec3(), up.as_vec3(), vfov, w, h).ok_or_else(|| {
            cx.error(
                node,
                "a sensor to_world with distinct view and up directions",
                "a degenerate one",
            )
        })?;
        self.camera = Some(camera);
        Ok(())
    }

    fn film(&mut self, cx: &FileCtx, node: Node) -> Result<(u32, u32), SceneError> {
        let ty = cx.req_attr(node, "type")?;
        if ty != "hdrfilm" {
            return Err(cx.unsupported(node, "<film type=\"hdrfilm\">"));
        }
        let mut p = Props::read(cx, node)?;
        let mut size = |name: &str, default: u32| -> Result<u32, SceneError> {
            match p.integer(cx, name)? {
                None => Ok(default),
                Some(v) if (1..=1 << 16).contains(&v) => Ok(v as u32),
                Some(v) => Err(cx.error(node, format!("a {name} of 1 to 65536 pixels"), format!("{v}"))),
            }
        };
        let w = size("width", 768)?;
        let h = size("height", 576)?;
        p.ignore(&[
            "pixel_format",
            "component_format",
            "file_format",
            "banner",
            "high_quality_edges",
        ]);
        for (v, n, _) in p.take_objects() {
            match (v, n.tag_name().name()) {
                (Value::Object, "rfilter") => {
                    if cx.attr(n, "type")?.as_deref() != Some("box") {
                        self.warnings.push(format!(
                            "{}: {}: psurf filters pixels with a box",
                            at(cx.name, cx.doc, n),
                            describe(n)
                        ));
                    }
                }
                _ => return Err(cx.unsupported(n, "an <rfilter> in the film")),
            }
        }
        p.done(cx)?;
        Ok((w, h))
    }

    /// A medium nested in a shape or sensor: read and given an id.
    fn nested_medium(&mut self, cx: &FileCtx, node: Node) -> Result<String, SceneError> {
        let m = medium(cx, node)?;
        let id = match cx.attr(node, "id")? {
            Some(id) => id,
            None => {
                self.anonymous += 1;
                format!("#medium{}", self.anonymous)
            }
        };
        self.media.insert(id.clone(), m);
        Ok(id)
    }

    fn media_ref(&self, cx: &FileCtx, node: Node, id: &str) -> Result<MediumSpec, SceneError> {
        self.media.get(id).copied().ok_or_else(|| {
            cx.error(
                node,
                "a <ref> to a medium defined in the file",
                format!("id \"{id}\", which no medium has"),
            )
        })
    }

    /// Records `id` as the scene's medium (psurf renders one).
    fn use_medium(&mut self, cx: &FileCtx, node: Node, id: &str, bounds: Option<Aabb>) -> Result<(), SceneError> {
        let spec = self.media_ref(cx, node, id)?;
        match &mut self.medium {
            Some((_, old, _)) if old != id => Err(cx.error(
                node,
                "one medium (psurf renders a single homogeneous medium)",
                format!("a second medium \"{id}\""),
            )),
            Some((_, _, b)) => {
                if bounds.is_some() {
                    if b.is_some() {
                        return Err(cx.error(node, "one box for the medium", "a second shape bounding it"));
                    }
                    *b = bounds;
                }
                Ok(())
            }
            None => {
                self.medium = Some((spec, id.to_owned(), bounds));
                Ok(())
            }
        }
    }

    fn shape(&mut self, cx: &FileCtx, node: Node) -> Result<(), SceneError> {
        let ty = cx.req_attr(node, "type")?;
        let mut p = Props::read(cx, node)?;
        let m = p.transform(cx, "to_world")?;
        let flip = p.boolean(cx, "flip_normals")?;
        p.ignore(&["face_normals"]);
        // Shapes in world space, front sides as Mitsuba's normals.
        let mirrored = m.determinant() < 0.0;
        let quad = |corner: DVec3, eu: DVec3, ev: DVec3, flip: bool| {
            let (c, u, v) = (
                m.transform_point3(corner),
                m.transform_vector3(eu),
                m.transform_vector3(ev),
            );
            let (u, v) = if flip != mirrored { (v, u) } else { (u, v) };
            Shape::Quad {
                corner: c.as_vec3(),
                edge_u: u.as_vec3(),
                edge_v: v.as_vec3(),
            }
        };
        let mut is_cube = false;
        let shapes: Vec<Shape> = match ty.as_str() {
            "rectangle" => vec![quad(DVec3::new(-1.0, -1.0, 0.0), 2.0 * DVec3::X, 2.0 * DVec3::Y, flip)],
            "cube" => {
                is_cube = true;
                let mut faces = Vec::new();
                for a in 0..3 {
                    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                    let e = |k: usize| DVec3::from(core::array::from_fn::<f64, 3, _>(|i| (i == k) as u8 as f64));
                    for s in [1.0, -1.0] {
                        // Front faces outwards: e_b × e_c = e_a; swapped for the -a face.
                        let (u, v) = if s > 0.0 { (e(b), e(c)) } else { (e(c), e(b)) };
                        faces.push(quad(s * e(a) - u - v, 2.0 * u, 2.0 * v, flip));
                    }
                }
                faces
            }
            "sphere" => {
                let center = p.point(cx, "center")?.unwrap_or(DVec3::ZERO);
                let radius = p.number(cx, "radius")?.unwrap_or(1.0);
                if radius <= 0.0 {
                    return Err(cx.error(node, "a positive radius", format!("{radius}")));
                }
                let cols = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()];
                let s = cols[0].length();
                let similar = cols.iter().all(|c| (c.length() - s).abs() <= 1e-6 * s)
                    && cols[0].dot(cols[1]).abs() <= 1e-6 * s * s
                    && cols[1].dot(cols[2]).abs() <= 1e-6 * s * s
                    && cols[0].dot(cols[2]).abs() <= 1e-6 * s * s;
                if !similar || s <= 0.0 {
                    return Err(cx.unsupported(
                        node,
                        "a sphere whose to_world keeps it round (rotation, uniform scale, translation)",
                    ));
                }
                vec![Shape::Sphere {
                    center: m.transform_point3(center).as_vec3(),
                    radius: (radius * s) as f32,
                }]
            }
            "disk" => {
                let pt = |k: usize| {
                    let a = std::f64::consts::TAU * (k % DISK_SEGMENTS) as f64 / DISK_SEGMENTS as f64;
                    m.transform_point3(DVec3::new(a.cos(), a.sin(), 0.0)).as_vec3()
                };
                let c = m.transform_point3(DVec3::ZERO).as_vec3();
                (0..DISK_SEGMENTS)
                    .map(|k| {
                        let (a, b) = if flip != mirrored {
                            (pt(k + 1), pt(k))
                        } else {
                            (pt(k), pt(k + 1))
                        };
                        Shape::Triangle { p: [c, a, b] }
                    })
                    .collect()
            }
            "obj" | "ply" => {
                let (name, n) = p
                    .text(cx, "filename")?
                    .ok_or_else(|| cx.error(node, "a <string name=\"filename\">", "none"))?;
                let here = at(cx.name, cx.doc, n);
                let path = cx.dir.join(&name);
                let triangles = if ty == "ply" {
                    crate::ply::read_ply(&path, &name)
                } else {
                    read_obj(&path, &name, &here, &mut self.warnings).map(|m| m.triangles)
                }
                .map_err(|(expected, found)| cx.error(n, expected, found))?;
                triangles
                    .into_iter()
                    .map(|t| {
                        let Shape::Triangle { p } = t else { return t };
                        let w = p.map(|v| m.transform_point3(v.as_dvec3()).as_vec3());
                        Shape::Triangle {
                            p: if flip { [w[0], w[2], w[1]] } else { w },
                        }
                    })
                    .collect()
            }
            _ => {
                return cx.stand_in(
                    node,
                    "<shape type=\"rectangle\">, \"cube\", \"sphere\", \"disk\", \"obj\" or \"ply\"",
                    "dropped",
                );
            }
        };
        if let Some(bad) = shapes.iter().find(|s| !shape_finite(s)) {
            return Err(cx.error(node, "a shape with finite coordinates", format!("{bad:?}")));
        }
        let mut bsdf = None;
        let mut emitter = None;
        let mut interior = None;
        for (v, n, name) in p.take_objects() {
            let tag = n.tag_name().name();
            match (v, tag) {
                (Value::Object, "bsdf") => bsdf = Some(self.bsdf(cx, n)?),
                (Value::Object, "emitter") => emitter = Some(n),
                (Value::Object, "medium") if name == "interior" => interior = Some(self.nested_medium(cx, n)?),
                (Value::Ref(id), _) if name == "interior" => {
                    self.media_ref(cx, n, &id)?;
                    interior = Some(id);
                }
                (Value::Ref(id), _) if name == "exterior" => {
                    return Err(cx.unsupported(
                        n,
                        &format!("media as the interior of a cube (exterior \"{id}\" is not read)"),
                    ));
                }
                (Value::Ref(id), _) => match self.bsdfs.get(&id) {
                    Some(b) => bsdf = Some(*b),
                    None if self.media.contains_key(&id) => {
                        return Err(cx.error(
                            n,
                            "<ref name=\"interior\" id=...> for a medium",
                            format!("<ref id=\"{id}\"> without that name"),
                        ));
                    }
                    None => {
                        return Err(cx.error(
                            n,
                            "a <ref> to a BSDF or medium defined in the file",
                            format!("id \"{id}\", which nothing has"),
                        ));
                    }
                },
                _ => return Err(cx.unsupported(n, "a <bsdf>, an area <emitter> or an interior <medium> in a shape")),
            }
        }
        p.done(cx)?;
        if let Some(id) = interior {
            if !is_cube {
                return Err(cx.unsupported(node, "a medium as the interior of a <shape type=\"cube\">"));
            }
            let bounds = axis_aligned_box(&shapes)
                .ok_or_else(|| cx.unsupported(node, "an axis-aligned medium cube (translate and scale only)"))?;
            self.use_medium(cx, node, &id, Some(bounds))?;
        }
        if let Some(e) = emitter {
            if matches!(shapes.first(), Some(Shape::Sphere { .. })) && flip {
                return Err(cx.unsupported(node, "a sphere emitter with outward normals"));
            }
            let radiance = self.area_emitter(cx, e)?;
            if let Some(Bsdf::Diffuse(a)) = bsdf
                && a.max_element() > 0.0
            {
                self.warnings.push(format!(
                    "{}: an emitter's shape reflects nothing in psurf (its BSDF is dropped)",
                    at(cx.name, cx.doc, node)
                ));
            }
            self.lights.push(Light::Area(AreaLight::new(shapes, radiance)));
            return Ok(());
        }
        match bsdf.unwrap_or(Bsdf::Diffuse(Vec3::splat(0.5))) {
            Bsdf::Null => {}
            Bsdf::Diffuse(albedo) => {
                for shape in shapes {
                    self.surfaces.push(Primitive {
                        shape,
                        material: Material::Diffuse(albedo),
                    });
                }
            }
        }
        Ok(())
    }

    /// An `<emitter type="area">` of a shape: its radiance.
    fn area_emitter(&mut self, cx: &FileCtx, node: Node) -> Result<Vec3, SceneError> {
        let ty = cx.req_attr(node, "type")?;
        if ty != "area" {
            return Err(cx.unsupported(node, "<emitter type=\"area\"> on a shape"));
        }
        let mut p = Props::read(cx, node)?;
        let r = non_negative_prop(cx, &mut p, "radiance", Vec3::ONE)?;
        p.done(cx)?;
        Ok(r)
    }

    /// A top-level `<emitter>`: point or spot.
    fn emitter(&mut self, cx: &FileCtx, node: Node) -> Result<(), SceneError> {
        let ty = cx.req_attr(node, "type")?;
        let mut p = Props::read(cx, node)?;
        let m = p.transform(cx, "to_world")?;
        let intensity = non_negative_prop(cx, &mut p, "intensity", Vec3::ONE)?;
        let light = match ty.as_str() {
            "point" => {
                let position = match p.point(cx, "position")? {
                    Some(q) => q,
                    None => m.transform_point3(DVec3::ZERO),
                };
                Light::Point {
                    position: position.as_vec3(),
                    intensity,
                }
            }
            "spot" => {
                let cutoff = p.number(cx, "cutoff_angle")?.unwrap_or(20.0);
                let beam = p.number(cx, "beam_width")?.unwrap_or(cutoff * 0.75);
                if !(cutoff > 0.0 && cutoff < 90.0) {
                    return Err(cx.error(node, "a cutoff_angle in (0, 90) degrees", format!("{cutoff}")));
                }
                let mut cutoff = cutoff;
                if beam < cutoff * (1.0 - 1e-3) && cx.approximate {
                    let mid = 0.5 * (beam + cutoff);
                    cx.stand_in(node, "", &format!("a hard-edged spot of half-angle {mid} (between beam_width {beam} and cutoff_angle {cutoff})"))?;
                    cutoff = mid;
                } else if beam < cutoff * (1.0 - 1e-3) {
                    return Err(cx.error(
                        node,
                        "a spot with beam_width equal to cutoff_angle (psurf's spot has a hard edge)",
                        format!(
                            "beam_width {beam} below cutoff_angle {cutoff} (Mitsuba's smooth falloff, which psurf does not support; Mitsuba's default beam_width is 3/4 of the cutoff)"
                        ),
                    ));
                }
                let position = m.transform_point3(DVec3::ZERO);
                let direction = m.transform_vector3(DVec3::Z);
                if direction.length() <= 0.0 {
                    return Err(cx.error(node, "a spot to_world that keeps +z", "a degenerate transform"));
                }
                Light::spot(
                    position.as_vec3(),
                    direction.normalize().as_vec3(),
                    intensity,
                    // As the JSON loader converts cone_deg.
                    (cutoff as f32).to_radians(),
                )
            }
            _ => {
                return cx.stand_in(
                    node,
                    "<emitter type=\"point\">, \"spot\", or \"area\" on a shape",
                    "dropped",
                );
            }
        };
        p.done(cx)?;
        self.lights.push(light);
        Ok(())
    }

    fn finish(mut self, file: &str) -> Result<LoadedScene, SceneError> {
        let whole = |expected: &str, found: &str| SceneError {
            file: file.to_owned(),
            path: String::new(),
            found: found.to_owned(),
            expected: expected.to_owned(),
        };
        let Some(camera) = self.camera.take() else {
            return Err(whole("a <sensor type=\"perspective\">", "no sensor"));
        };
        if self.lights.is_empty() {
            return Err(whole("at least one emitter (area, point or spot)", "none"));
        }
        if let Some(id) = self.camera_medium.clone() {
            let spec = self.media[&id];
            match &self.medium {
                Some((_, old, _)) if *old != id => {
                    return Err(whole(
                        "the sensor in the medium that the scene's cube holds",
                        &format!("the sensor in \"{id}\" and a cube of \"{old}\""),
                    ));
                }
                Some(_) => {}
                None => self.medium = Some((spec, id, None)),
            }
        }
        let medium = self
            .medium
            .map(|(s, _, bounds)| Medium::new(s.sigma_s, s.sigma_a, s.phase, bounds));
        Ok(LoadedScene {
            name: file.to_owned(),
            scene: Scene::new(camera, medium, self.lights, self.surfaces),
            warnings: self.warnings,
            render: self.render,
            setup: Default::default(),
        })
    }
}

fn shape_finite(s: &Shape) -> bool {
    match *s {
        Shape::Quad { corner, edge_u, edge_v } => corner.is_finite() && edge_u.is_finite() && edge_v.is_finite(),
        Shape::Triangle { p } => p.iter().all(|v| v.is_finite()),
        Shape::Sphere { center, radius } => center.is_finite() && radius.is_finite(),
    }
}

/// The box of a cube's six faces, if each face is axis-aligned.
fn axis_aligned_box(faces: &[Shape]) -> Option<Aabb> {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for f in faces {
        let Shape::Quad { corner, edge_u, edge_v } = *f else {
            return None;
        };
        for e in [edge_u, edge_v] {
            let big = e.abs().max_element();
            if (e.abs().cmpgt(Vec3::splat(1e-6 * big))).bitmask().count_ones() != 1 {
                return None;
            }
        }
        for p in [corner, corner + edge_u, corner + edge_v, corner + edge_u + edge_v] {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    lo.cmplt(hi).all().then(|| Aabb::new(lo, hi))
}
