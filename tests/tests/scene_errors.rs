//! Every kind of bad scene gives one clear error naming the file, the JSON
//! path of the field, what was found and what was expected.

use psurf::scene_file::{load, load_str};
use std::path::Path;

const BASE: &str = r#"{
  "camera": {"position": [0, 1, 0.9], "look_at": [0, 1, -1], "up": [0, 1, 0], "fov_deg": 60, "resolution": [16, 16]},
  "medium": {"sigma_s": 0.4, "sigma_a": [0.1, 0.1, 0.1], "phase": {"type": "hg", "g": 0.0}, "bounds": {"min": [-1, 0, -1], "max": [1, 2, 1]}},
  "lights": [
    {"type": "point", "position": [0, 1.5, 0], "intensity": 5},
    {"type": "spot", "position": [0, 1.9, 0], "direction": [0, -1, 0], "intensity": 20, "cone_deg": 25},
    {"type": "quad", "corner": [-0.25, 1.98, -0.25], "edge_u": [0.5, 0, 0], "edge_v": [0, 0, 0.5], "radiance": 10},
    {"type": "sphere", "center": [0, 1, 0], "radius": 0.1, "radiance": 4}
  ],
  "surfaces": [
    {"type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2], "albedo": 0.5},
    {"type": "sphere", "center": [0.5, 0.3, 0], "radius": 0.3, "albedo": 0.8}
  ]
}"#;

/// Loads BASE with `from` replaced by `to` and returns the error message.
fn error_of(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test bug: {from:?} not in the base scene");
    let text = BASE.replacen(from, to, 1);
    match load_str("bad.json", &text, Path::new(".")) {
        Ok(_) => panic!("scene with {from:?} -> {to:?} loaded without error"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(msg: &str, path: &str, expected: &str) {
    assert!(msg.starts_with("bad.json: "), "message does not name the file: {msg}");
    assert!(
        msg.contains(&format!("`{path}`")),
        "message does not name `{path}`: {msg}"
    );
    assert!(msg.contains(expected), "message does not say {expected:?}: {msg}");
}

#[test]
fn base_scene_loads() {
    let s = load_str("base.json", BASE, Path::new(".")).unwrap();
    assert_eq!(s.scene.lights.len(), 4);
    assert_eq!(s.scene.surfaces.len(), 2);
}

#[test]
fn missing_field() {
    let m = error_of(r#""fov_deg": 60, "#, "");
    assert_names(&m, "camera.fov_deg", "missing");
}

#[test]
fn missing_required_section() {
    let m = error_of(r#""type": "point", "position": [0, 1.5, 0], "#, r#""type": "point", "#);
    assert_names(&m, "lights[0].position", "missing");
}

#[test]
fn wrong_type() {
    let m = error_of(r#""position": [0, 1, 0.9]"#, r#""position": "here""#);
    assert_names(&m, "camera.position", "array of 3 finite numbers");
    assert!(m.contains("\"here\""), "{m}");
}

#[test]
fn wrong_vector_length() {
    let m = error_of(r#""look_at": [0, 1, -1]"#, r#""look_at": [0, 1]"#);
    assert_names(&m, "camera.look_at", "array of 3");
}

#[test]
fn nan_value() {
    let m = error_of(r#""sigma_s": 0.4"#, r#""sigma_s": NaN"#);
    assert_names(&m, "medium.sigma_s", ">= 0");
    assert!(m.contains("NaN"), "{m}");
}

#[test]
fn infinite_value() {
    let m = error_of(r#""intensity": 5"#, r#""intensity": Infinity"#);
    assert_names(&m, "lights[0].intensity", ">= 0");
    let m = error_of(r#""radiance": 10"#, r#""radiance": 1e999"#);
    assert_names(&m, "lights[2].radiance", ">= 0");
    let m = error_of(r#""corner": [-1, 0, -1]"#, r#""corner": [-1, -Infinity, -1]"#);
    assert_names(&m, "surfaces[0].corner", "finite");
}

#[test]
fn value_beyond_f32() {
    let m = error_of(r#""radius": 0.3"#, r#""radius": 1e300"#);
    assert_names(&m, "surfaces[1].radius", "finite");
}

#[test]
fn negative_coefficient() {
    let m = error_of(r#""sigma_a": [0.1, 0.1, 0.1]"#, r#""sigma_a": [0.1, -0.1, 0.1]"#);
    assert_names(&m, "medium.sigma_a", ">= 0");
}

#[test]
fn negative_emission() {
    let m = error_of(r#""radiance": 4"#, r#""radiance": -4"#);
    assert_names(&m, "lights[3].radiance", ">= 0");
}

#[test]
fn albedo_above_one() {
    let m = error_of(r#""albedo": 0.5"#, r#""albedo": 1.5"#);
    assert_names(&m, "surfaces[0].albedo", "[0, 1]");
}

#[test]
fn hg_g_out_of_range() {
    for g in ["1", "-1", "1.5"] {
        let m = error_of(r#""g": 0.0"#, &format!(r#""g": {g}"#));
        assert_names(&m, "medium.phase.g", "(-1, 1)");
    }
}

#[test]
fn unknown_phase_type() {
    let m = error_of(r#""type": "hg""#, r#""type": "rayleigh""#);
    assert_names(&m, "medium.phase.type", "\"isotropic\" or \"hg\"");
}

#[test]
fn zero_length_edge() {
    let m = error_of(r#""edge_u": [0.5, 0, 0]"#, r#""edge_u": [0, 0, 0]"#);
    assert_names(&m, "lights[2].edge_u", "non-zero vector");
}

#[test]
fn parallel_edges() {
    let m = error_of(r#""edge_v": [0, 0, 2]"#, r#""edge_v": [-3, 0, 0]"#);
    assert_names(&m, "surfaces[0].edge_v", "not parallel");
}

#[test]
fn zero_radius() {
    let m = error_of(r#""radius": 0.1"#, r#""radius": 0"#);
    assert_names(&m, "lights[3].radius", "positive");
}

#[test]
fn zero_spot_direction() {
    let m = error_of(r#""direction": [0, -1, 0]"#, r#""direction": [0, 0, 0]"#);
    assert_names(&m, "lights[1].direction", "non-zero");
}

#[test]
fn spot_cone_out_of_range() {
    let m = error_of(r#""cone_deg": 25"#, r#""cone_deg": 0"#);
    assert_names(&m, "lights[1].cone_deg", "(0, 180)");
}

#[test]
fn fov_out_of_range() {
    for fov in ["0", "180", "-10", "200"] {
        let m = error_of(r#""fov_deg": 60"#, &format!(r#""fov_deg": {fov}"#));
        assert_names(&m, "camera.fov_deg", "(0, 180)");
    }
}

#[test]
fn zero_resolution() {
    let m = error_of(r#""resolution": [16, 16]"#, r#""resolution": [0, 16]"#);
    assert_names(&m, "camera.resolution[0]", "integer in [1,");
    let m = error_of(r#""resolution": [16, 16]"#, r#""resolution": [16, 2.5]"#);
    assert_names(&m, "camera.resolution[1]", "integer");
    let m = error_of(r#""resolution": [16, 16]"#, r#""resolution": [16]"#);
    assert_names(&m, "camera.resolution", "[width, height]");
}

#[test]
fn camera_up_parallel_to_view() {
    let m = error_of(r#""up": [0, 1, 0], "fov_deg""#, r#""up": [0, 0, 1], "fov_deg""#);
    assert_names(&m, "camera.up", "not parallel");
}

#[test]
fn empty_medium_box() {
    let m = error_of(r#""max": [1, 2, 1]"#, r#""max": [1, 0, 1]"#);
    assert_names(&m, "medium.bounds.max", "greater than `min`");
}

#[test]
fn unknown_light_type() {
    let m = error_of(r#""type": "point""#, r#""type": "laser""#);
    assert_names(
        &m,
        "lights[0].type",
        "\"point\", \"spot\", \"quad\", \"sphere\", \"mesh\"",
    );
    assert!(m.contains("\"laser\""), "{m}");
}

#[test]
fn unknown_surface_type() {
    let m = error_of(
        r#""type": "sphere", "center": [0.5"#,
        r#""type": "cube", "center": [0.5"#,
    );
    assert_names(&m, "surfaces[1].type", "\"mesh\", \"quad\", \"sphere\"");
}

#[test]
fn unknown_key() {
    let m = error_of(r#""fov_deg": 60"#, r#""fov": 60"#);
    assert_names(&m, "camera.fov", "one of the fields");
    let m = error_of(
        r#""radius": 0.1, "radiance": 4"#,
        r#""radius": 0.1, "radiance": 4, "colour": 1"#,
    );
    assert_names(&m, "lights[3].colour", "one of the fields");
    // A field of another light type is unknown for this one.
    let m = error_of(r#""intensity": 5}"#, r#""intensity": 5, "radius": 1}"#);
    assert_names(&m, "lights[0].radius", "one of the fields");
}

#[test]
fn duplicate_key() {
    let m = error_of(r#""fov_deg": 60"#, r#""fov_deg": 60, "fov_deg": 50"#);
    assert_names(&m, "camera.fov_deg", "at most once");
}

#[test]
fn empty_lights() {
    let start = BASE.find(r#""lights": ["#).unwrap();
    let end = BASE.find(r#""surfaces""#).unwrap();
    let text = format!("{}\"lights\": [],\n  {}", &BASE[..start], &BASE[end..]);
    let m = load_str("bad.json", &text, Path::new(".")).unwrap_err().to_string();
    assert_names(&m, "lights", "non-empty array");
}

#[test]
fn syntax_error() {
    let text = BASE.replacen(r#""fov_deg": 60,"#, r#""fov_deg": 60,,"#, 1);
    let m = load_str("bad.json", &text, Path::new(".")).unwrap_err().to_string();
    assert!(
        m.starts_with("bad.json: ") && m.contains("syntax error") && m.contains("line"),
        "{m}"
    );
}

#[test]
fn unreadable_scene_file() {
    let m = load("/nonexistent/psurf/scene.json").unwrap_err().to_string();
    assert!(
        m.contains("/nonexistent/psurf/scene.json") && m.contains("readable"),
        "{m}"
    );
}

#[test]
fn unknown_builtin() {
    let m = load("builtin:nope").unwrap_err().to_string();
    assert!(m.contains("nope") && m.contains("builtin:fog-room"), "{m}");
}

/// A fresh folder for files of one test.
fn temp_dir(tag: &str) -> psurf_tests::Scratch {
    psurf_tests::scratch(tag)
}

fn mesh_scene(dir: &Path, obj: Option<&str>) -> String {
    if let Some(text) = obj {
        std::fs::write(dir.join("m.obj"), text).unwrap();
    }
    let scene = BASE.replacen(
        r#""surfaces": ["#,
        r#""surfaces": [
    {"type": "mesh", "file": "m.obj", "albedo": 0.5},"#,
        1,
    );
    let path = dir.join("scene.json");
    std::fs::write(&path, scene).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn obj_mesh_loads_relative_to_scene() {
    let dir = temp_dir("obj-ok");
    let path = mesh_scene(&dir, Some("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"));
    let s = load(&path).unwrap_or_else(|e| panic!("{e}"));
    // The quad face is triangulated into two triangles.
    assert_eq!(s.scene.surfaces.len(), 2 + 2);
}

#[test]
fn unreadable_obj() {
    let dir = temp_dir("obj-missing");
    let path = mesh_scene(&dir, None);
    let m = load(&path).unwrap_err().to_string();
    assert!(
        m.contains("`surfaces[0].file`") && m.contains("m.obj") && m.contains("cannot be read"),
        "{m}"
    );
}

#[test]
fn malformed_obj() {
    let dir = temp_dir("obj-bad");
    let path = mesh_scene(&dir, Some("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n"));
    let m = load(&path).unwrap_err().to_string();
    assert!(m.contains("`surfaces[0].file`") && m.contains("not a valid OBJ"), "{m}");
}

#[test]
fn obj_with_nan_vertex() {
    let dir = temp_dir("obj-nan");
    let path = mesh_scene(&dir, Some("v 0 0 0\nv nan 0 0\nv 1 1 0\nf 1 2 3\n"));
    let m = load(&path).unwrap_err().to_string();
    assert!(m.contains("`surfaces[0].file`") && m.contains("finite"), "{m}");
}

#[test]
fn obj_without_triangles() {
    let dir = temp_dir("obj-empty");
    let path = mesh_scene(&dir, Some("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"));
    let m = load(&path).unwrap_err().to_string();
    assert!(
        m.contains("`surfaces[0].file`") && m.contains("non-degenerate triangle"),
        "{m}"
    );
}
