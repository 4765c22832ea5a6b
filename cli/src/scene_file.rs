//! Scene files (JSON, version 1) and built-in scenes.
//!
//! The format is documented in docs/cli.md. Every field is validated; a bad
//! scene gives a [`SceneError`] naming the file, the JSON path of the field,
//! what was found and what was expected.

use crate::json::{self, Located, Node, Object, SceneError};
use crate::render::SceneSetup;
use glam::Vec3;
use psurf_core::camera::Camera;
use psurf_core::geometry::{Aabb, Shape};
use psurf_core::light::{AreaLight, Light};
use psurf_core::medium::Medium;
use psurf_core::phase::Phase;
use psurf_core::scene::{Material, Primitive, Scene};
use std::path::{Path, PathBuf};

/// The built-in scenes: name, one-line description, JSON text.
pub const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "fog-room",
        "closed 2x2x2 Cornell-style room in isotropic fog, 0.5x0.5 quad light under the ceiling (default)",
        include_str!("../scenes/fog-room.json"),
    ),
    (
        "fog-point",
        "a point light in unbounded isotropic fog, no surfaces",
        include_str!("../scenes/fog-point.json"),
    ),
    (
        "fog-spot",
        "a spot light in a fog box above a diffuse floor",
        include_str!("../scenes/fog-spot.json"),
    ),
];

/// The scene used when none is given.
pub const DEFAULT_SCENE: &str = "builtin:fog-room";

/// A loaded scene.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// What was loaded (`builtin:NAME` or the file path).
    pub name: String,
    /// The scene.
    pub scene: Scene,
    /// Non-fatal remarks (e.g. an OBJ's material library could not be read).
    pub warnings: Vec<String>,
    /// What the file says about the render (Mitsuba's integrator and
    /// sampler); flags given on the command line win.
    pub render: RenderHints,
    /// The scene's BVH and occluders, built on first use ([`LoadedScene::setup`]).
    pub setup: SetupCell,
}

/// A scene's [`SceneSetup`], built once on first use and shared by clones.
#[derive(Clone, Default)]
pub struct SetupCell(std::sync::Arc<std::sync::OnceLock<SceneSetup>>);

impl std::fmt::Debug for SetupCell {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let built = self.0.get().map(|s| s.time);
        write!(f, "SetupCell({built:?})")
    }
}

impl LoadedScene {
    /// The scene's BVH and occluders, built on the first call (the build
    /// time is in [`SceneSetup::time`]). The scene's geometry must not
    /// change afterwards; a changed scene is a new [`LoadedScene`].
    pub fn setup(&self) -> &SceneSetup {
        self.setup.0.get_or_init(|| SceneSetup::new(self))
    }
}

/// Render settings a scene file may carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderHints {
    /// The bounce limit (`--max-bounces`).
    pub max_bounces: Option<u32>,
    /// Camera samples per pixel in all, when neither `--time` nor
    /// `--passes` is given.
    pub spp: Option<u32>,
}

/// The largest `--max-bounces`.
pub const MAX_BOUNCES: u32 = 127;

/// The JSON text of a built-in scene.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _, _)| *n == name).map(|(_, _, t)| *t)
}

/// Loads `builtin:NAME` or a scene file.
pub fn load(spec: &str) -> Result<LoadedScene, SceneError> {
    load_with(spec, false)
}

/// [`load`]; `approximate` gives Mitsuba elements psurf cannot render a
/// documented stand-in instead of an error (`--approximate`).
pub fn load_with(spec: &str, approximate: bool) -> Result<LoadedScene, SceneError> {
    if spec == format!("builtin:{}", crate::furnished::NAME) {
        let mut room = load("builtin:fog-room")?;
        let s = room.scene;
        let mut surfaces = s.surfaces;
        surfaces.extend(crate::furnished::furniture());
        room.scene = Scene::new(s.camera, s.medium, s.lights, surfaces);
        room.name = spec.to_owned();
        return Ok(room);
    }
    if let Some(name) = spec.strip_prefix("builtin:") {
        let text = builtin_text(name).ok_or_else(|| SceneError {
            file: spec.to_owned(),
            path: String::new(),
            found: format!("no built-in scene named \"{name}\""),
            expected: format!(
                "one of {}, builtin:{}",
                BUILTIN
                    .iter()
                    .map(|(n, _, _)| format!("builtin:{n}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                crate::furnished::NAME
            ),
        })?;
        return load_str(spec, text, Path::new("."));
    }
    let (text, dir) = read_scene_text(spec)?;
    if Path::new(spec)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
    {
        return crate::mitsuba::load_str_with(spec, &text, &dir, approximate);
    }
    load_str(spec, &text, &dir)
}

/// The text of the scene file `spec` and the folder its relative paths
/// resolve against.
pub(crate) fn read_scene_text(spec: &str) -> Result<(String, PathBuf), SceneError> {
    let text = std::fs::read_to_string(spec).map_err(|e| SceneError {
        file: spec.to_owned(),
        path: String::new(),
        found: format!("an unreadable file ({e})"),
        expected: "a readable scene file".to_owned(),
    })?;
    let dir = Path::new(spec)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    Ok((text, dir))
}

/// Loads a scene from JSON text; relative paths resolve against `dir`.
pub fn load_str(file: &str, text: &str, dir: &Path) -> Result<LoadedScene, SceneError> {
    let root = json::parse(file, text)?;
    let root = Located::root(file, &root);
    let mut warnings = Vec::new();
    let (scene, render) = read_scene(root.node(), dir, &mut warnings)?;
    Ok(LoadedScene {
        name: file.to_owned(),
        scene,
        warnings,
        render,
        setup: SetupCell::default(),
    })
}

fn read_render(l: &Located) -> Result<RenderHints, SceneError> {
    let o = l.node().object(&["max_bounces", "spp"])?;
    Ok(RenderHints {
        max_bounces: o
            .get("max_bounces")
            .map(|v| v.node().integer(1, MAX_BOUNCES as u64))
            .transpose()?
            .map(|v| v as u32),
        spp: o
            .get("spp")
            .map(|v| v.node().integer(1, u32::MAX as u64))
            .transpose()?
            .map(|v| v as u32),
    })
}

fn read_scene(root: Node, dir: &Path, warnings: &mut Vec<String>) -> Result<(Scene, RenderHints), SceneError> {
    let obj = root.object(&["version", "camera", "medium", "lights", "surfaces", "render"])?;
    let render = obj
        .get("render")
        .map(|r| read_render(&r))
        .transpose()?
        .unwrap_or_default();
    if let Some(v) = obj.get("version") {
        v.node().integer(1, 1)?;
    }
    let camera = read_camera(&obj.req("camera", "a camera object")?)?;
    let medium = obj.get("medium").map(|m| read_medium(&m)).transpose()?;
    let lights_node = obj.req("lights", "an array of lights")?;
    let lights_list = lights_node.node().array()?;
    if lights_list.is_empty() {
        return Err(lights_node.node().error("a non-empty array of lights"));
    }
    let lights = lights_list
        .iter()
        .map(|l| read_light(l, dir, warnings))
        .collect::<Result<Vec<_>, _>>()?;
    let mut surfaces = Vec::new();
    if let Some(s) = obj.get("surfaces") {
        for item in s.node().array()? {
            read_surface(&item, dir, warnings, &mut surfaces)?;
        }
    }
    Ok((Scene::new(camera, medium, lights, surfaces), render))
}

fn read_camera(l: &Located) -> Result<Camera, SceneError> {
    let o = l
        .node()
        .object(&["position", "look_at", "up", "fov_deg", "resolution"])?;
    let position = o.req("position", "a point [x, y, z]")?.node().vec3()?;
    let look_at_l = o.req("look_at", "a point [x, y, z]")?;
    let look_at = look_at_l.node().vec3()?;
    let up_l = o.req("up", "a vector [x, y, z]")?;
    let up = up_l.node().direction()?;
    let fov = o
        .req("fov_deg", "a number in (0, 180)")?
        .node()
        .number_in(0.0, false, 180.0, false)?;
    let res_l = o.req("resolution", "[width, height]")?;
    let res = res_l.node().array()?;
    if res.len() != 2 {
        return Err(res_l.node().error("an array [width, height] of two positive integers"));
    }
    let w = res[0].node().integer(1, 1 << 16)? as u32;
    let h = res[1].node().integer(1, 1 << 16)? as u32;
    if (look_at - position).length_squared() <= 0.0 {
        return Err(look_at_l.node().error("a point different from camera.position"));
    }
    Camera::new(position, look_at, up, fov, w, h).ok_or_else(|| {
        up_l.node()
            .error("a vector not parallel to the view direction (look_at - position)")
    })
}

fn read_medium(l: &Located) -> Result<Medium, SceneError> {
    let o = l.node().object(&["sigma_s", "sigma_a", "phase", "bounds"])?;
    let sigma_s = o.req("sigma_s", "a colour >= 0")?.node().rgb(None)?;
    let sigma_a = o.req("sigma_a", "a colour >= 0")?.node().rgb(None)?;
    let phase = match o.get("phase") {
        None => Phase::Isotropic,
        Some(p) => read_phase(&p)?,
    };
    let bounds = o.get("bounds").map(|b| read_bounds(&b)).transpose()?;
    let m = Medium::new(sigma_s, sigma_a, phase, bounds);
    if !m.sigma_t.is_finite() {
        return Err(o
            .req("sigma_s", "")?
            .node()
            .error("coefficients whose sum sigma_s + sigma_a is finite in f32"));
    }
    Ok(m)
}

fn read_phase(l: &Located) -> Result<Phase, SceneError> {
    let o = l.node().object(&["type", "g"])?;
    let t = o.req("type", "\"isotropic\" or \"hg\"")?;
    match t.node().string()? {
        "isotropic" => {
            if let Some(g) = o.get("g") {
                return Err(g
                    .node()
                    .error_found("no `g` for an isotropic phase function", "a `g` field"));
            }
            Ok(Phase::Isotropic)
        }
        "hg" => {
            let g = o
                .req("g", "a number in (-1, 1)")?
                .node()
                .number_in(-1.0, false, 1.0, false)?;
            Ok(Phase::HenyeyGreenstein { g })
        }
        _ => Err(t.node().error("\"isotropic\" or \"hg\"")),
    }
}

fn read_bounds(l: &Located) -> Result<Aabb, SceneError> {
    let o = l.node().object(&["min", "max"])?;
    let min = o.req("min", "a point [x, y, z]")?.node().vec3()?;
    let max_l = o.req("max", "a point [x, y, z]")?;
    let max = max_l.node().vec3()?;
    if !min.cmplt(max).all() {
        return Err(max_l.node().error("a point greater than `min` in every coordinate"));
    }
    Ok(Aabb::new(min, max))
}

/// Reads `corner`, `edge_u`, `edge_v` of a quad.
fn read_quad(o: &Object) -> Result<Shape, SceneError> {
    let corner = o.req("corner", "a point [x, y, z]")?.node().vec3()?;
    let eu = o.req("edge_u", "a non-zero vector [x, y, z]")?.node().direction()?;
    let ev_l = o.req("edge_v", "a non-zero vector [x, y, z]")?;
    let ev = ev_l.node().direction()?;
    let cross = eu.cross(ev).length();
    if cross.is_nan() || cross <= 1.0e-6 * eu.length() * ev.length() || !cross.is_finite() {
        return Err(ev_l.node().error("a vector not parallel to edge_u"));
    }
    Ok(Shape::Quad {
        corner,
        edge_u: eu,
        edge_v: ev,
    })
}

fn read_sphere(o: &Object) -> Result<Shape, SceneError> {
    let center = o.req("center", "a point [x, y, z]")?.node().vec3()?;
    let radius = o.req("radius", "a positive number")?.node().positive()?;
    Ok(Shape::Sphere { center, radius })
}

fn read_type<'a>(o: &Object<'a>, types: &str) -> Result<(Located<'a>, String), SceneError> {
    let t = o.req("type", types)?;
    let name = t.node().string()?.to_owned();
    Ok((t, name))
}

fn type_error(t: &Located, types: &str) -> SceneError {
    t.node().error(types)
}

fn read_light(l: &Located, dir: &Path, warnings: &mut Vec<String>) -> Result<Light, SceneError> {
    const TYPES: &str = "one of \"point\", \"spot\", \"quad\", \"sphere\", \"mesh\"";
    let peek = l.node().object(&[
        "type",
        "position",
        "intensity",
        "direction",
        "cone_deg",
        "corner",
        "edge_u",
        "edge_v",
        "radiance",
        "center",
        "radius",
        "file",
    ]);
    // Read the type first so that unknown-field errors name the right field set.
    let generic = peek?;
    let (t, ty) = read_type(&generic, TYPES)?;
    let fields: &'static [&'static str] = match ty.as_str() {
        "point" => &["type", "position", "intensity"],
        "spot" => &["type", "position", "direction", "intensity", "cone_deg"],
        "quad" => &["type", "corner", "edge_u", "edge_v", "radiance"],
        "sphere" => &["type", "center", "radius", "radiance"],
        "mesh" => &["type", "file", "radiance"],
        _ => return Err(type_error(&t, TYPES)),
    };
    let o = l.node().object(fields)?;
    let rgb = |key: &str| -> Result<Vec3, SceneError> { o.req(key, "a colour >= 0")?.node().rgb(None) };
    Ok(match ty.as_str() {
        "point" => Light::Point {
            position: o.req("position", "a point [x, y, z]")?.node().vec3()?,
            intensity: rgb("intensity")?,
        },
        "spot" => {
            let position = o.req("position", "a point [x, y, z]")?.node().vec3()?;
            let direction = o.req("direction", "a non-zero vector [x, y, z]")?.node().direction()?;
            let intensity = rgb("intensity")?;
            let cone = o
                .req("cone_deg", "a number in (0, 180)")?
                .node()
                .number_in(0.0, false, 180.0, false)?;
            Light::spot(position, direction, intensity, cone.to_radians())
        }
        "quad" => Light::Area(AreaLight::new(vec![read_quad(&o)?], rgb("radiance")?)),
        "sphere" => Light::Area(AreaLight::new(vec![read_sphere(&o)?], rgb("radiance")?)),
        _ => {
            let file = o.req("file", "an OBJ or PLY file name")?;
            let mesh = load_obj(&file, dir, warnings)?;
            let area: f32 = mesh.triangles.iter().map(Shape::area).sum();
            if area.is_nan() || area <= 0.0 {
                return Err(file
                    .node()
                    .error_found("an OBJ with non-zero surface area", "only degenerate triangles"));
            }
            Light::Area(AreaLight::new(mesh.triangles, rgb("radiance")?))
        }
    })
}

fn read_surface(
    l: &Located,
    dir: &Path,
    warnings: &mut Vec<String>,
    out: &mut Vec<Primitive>,
) -> Result<(), SceneError> {
    const TYPES: &str = "one of \"mesh\", \"quad\", \"sphere\"";
    let generic = l.node().object(&[
        "type", "file", "albedo", "corner", "edge_u", "edge_v", "center", "radius",
    ])?;
    let (t, ty) = read_type(&generic, TYPES)?;
    let fields: &'static [&'static str] = match ty.as_str() {
        "mesh" => &["type", "file", "albedo"],
        "quad" => &["type", "corner", "edge_u", "edge_v", "albedo"],
        "sphere" => &["type", "center", "radius", "albedo"],
        _ => return Err(type_error(&t, TYPES)),
    };
    let o = l.node().object(fields)?;
    let albedo = o.get("albedo").map(|a| a.node().rgb(Some(1.0))).transpose()?;
    const DEFAULT_ALBEDO: f32 = 0.8;
    let diffuse = |a: Option<Vec3>| Material::Diffuse(a.unwrap_or(Vec3::splat(DEFAULT_ALBEDO)));
    match ty.as_str() {
        "quad" => out.push(Primitive {
            shape: read_quad(&o)?,
            material: diffuse(albedo),
        }),
        "sphere" => out.push(Primitive {
            shape: read_sphere(&o)?,
            material: diffuse(albedo),
        }),
        _ => {
            let file = o.req("file", "an OBJ or PLY file name")?;
            let mesh = load_obj(&file, dir, warnings)?;
            for (tri, kd) in mesh.triangles.into_iter().zip(mesh.kd) {
                out.push(Primitive {
                    shape: tri,
                    material: diffuse(albedo.or(kd)),
                });
            }
        }
    }
    Ok(())
}

/// Triangles of an OBJ file with each triangle's material Kd, if any.
pub(crate) struct ObjMesh {
    pub(crate) triangles: Vec<Shape>,
    pub(crate) kd: Vec<Option<Vec3>>,
}

fn load_obj(file: &Located, dir: &Path, warnings: &mut Vec<String>) -> Result<ObjMesh, SceneError> {
    let node = file.node();
    let name = node.string()?;
    let at = format!("{}: field `{}`", node.file(), node.path());
    let path = dir.join(name);
    let mesh = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("ply")) {
        crate::ply::read_ply(&path, name).map(|triangles| ObjMesh {
            kd: vec![None; triangles.len()],
            triangles,
        })
    } else {
        read_obj(&path, name, &at, warnings)
    };
    mesh.map_err(|(expected, found)| node.error_found(expected, found))
}

/// The triangles of the OBJ file at `path` (`name` as the scene gives it;
/// `at`: where the scene names it, for warnings), or what was expected and
/// what was found.
pub(crate) fn read_obj(
    path: &Path,
    name: &str,
    at: &str,
    warnings: &mut Vec<String>,
) -> Result<ObjMesh, (String, String)> {
    let shown = path.display().to_string();
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, materials) = tobj::load_obj(path, &opts).map_err(|e| {
        let found = match e {
            tobj::LoadError::OpenFileFailed | tobj::LoadError::ReadError => {
                format!("\"{name}\", which cannot be read ({shown}: {e})")
            }
            _ => format!("\"{name}\", which is not a valid OBJ ({shown}: {e})"),
        };
        ("a readable OBJ file".to_owned(), found)
    })?;
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            warnings.push(format!(
                "{at}: the material library of {shown} could not be read ({e}); using the default albedo"
            ));
            Vec::new()
        }
    };
    let mut mesh = ObjMesh {
        triangles: Vec::new(),
        kd: Vec::new(),
    };
    for m in &models {
        let kd = m
            .mesh
            .material_id
            .and_then(|i| materials.get(i))
            .and_then(|mat| mat.diffuse)
            .map(Vec3::from)
            .filter(|c| c.is_finite() && c.cmpge(Vec3::ZERO).all() && c.cmple(Vec3::ONE).all());
        let pos = &m.mesh.positions;
        for (ti, tri) in m.mesh.indices.chunks_exact(3).enumerate() {
            let mut p = [Vec3::ZERO; 3];
            for k in 0..3 {
                let i = tri[k] as usize * 3;
                let v = pos.get(i..i + 3).map(|s| Vec3::new(s[0], s[1], s[2])).ok_or_else(|| {
                    (
                        "a valid OBJ file".to_owned(),
                        format!(
                            "\"{name}\": face {ti} of object \"{}\" indexes a missing vertex",
                            m.name
                        ),
                    )
                })?;
                if !v.is_finite() {
                    return Err((
                        "an OBJ file with finite vertex positions".to_owned(),
                        format!("\"{name}\": a non-finite vertex in object \"{}\"", m.name),
                    ));
                }
                p[k] = v;
            }
            let shape = Shape::Triangle { p };
            if shape.area() > 0.0 {
                mesh.triangles.push(shape);
                mesh.kd.push(kd);
            }
        }
    }
    if mesh.triangles.is_empty() {
        return Err((
            "an OBJ file with at least one non-degenerate triangle".to_owned(),
            format!("\"{name}\" with none"),
        ));
    }
    Ok(mesh)
}
