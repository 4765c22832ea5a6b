//! Fuzzing the scene loader and the OBJ path with structured mutations.
//!
//! Starting from the built-in scenes, a mesh scene and its OBJ file, each
//! case applies a few random mutations (numbers replaced by extreme values,
//! NaN, infinities and huge integers; spans deleted, duplicated or truncated;
//! keys and values swapped for other ones; random bytes inserted) to the
//! scene text or to the OBJ text, and loads it. The loader must never panic:
//! it returns a scene or an error naming the file. Every tenth scene that
//! loads is rendered at 4×4 pixels with the path tracer and with photon
//! planes, and must give finite pixels.
//!
//! Runs for `PSURF_FUZZ_SECS` seconds (default 3; CI runs 60 in a separate
//! step) and prints the number of executions; `PSURF_FUZZ_SEED` picks the
//! seed (default 1). A failure prints the seed, the case number and the text.

use psurf::render::{RenderSettings, render};
use psurf::scene_file::{BUILTIN, load_str};
use psurf_core::estimator::Combine;
use psurf_core::pt::{PathClass, PtConfig};
use psurf_core::rng::Rng;
use psurf_tests::photon_settings;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

const MESH_SCENE: &str = r#"{
  "camera": {"position": [0, 1, 3], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov_deg": 50, "resolution": [8, 6]},
  "medium": {"sigma_s": [0.3, 0.4, 0.5], "sigma_a": 0.05, "phase": {"type": "hg", "g": 0.4},
             "bounds": {"min": [-2, -1, -2], "max": [2, 3, 2]}},
  "lights": [{"type": "quad", "corner": [-0.3, 2, -0.3], "edge_u": [0.6, 0, 0], "edge_v": [0, 0, 0.6], "radiance": 4},
             {"type": "mesh", "file": "m.obj", "radiance": [1, 2, 3]}],
  "surfaces": [{"type": "mesh", "file": "m.obj", "albedo": 0.5},
               {"type": "sphere", "center": [0.5, 0.5, 0], "radius": 0.3, "albedo": [0.2, 0.4, 0.8]}]
}"#;

const OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0.5\nvn 0 0 1\nf 1 2 3\nf 2 4 3\nf 1//1 2//1 4//1\n";

const PLY_ASCII: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0.5\n4 0 1 2 3\n";

const EXTREMES: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1e38",
    "-1e38",
    "1e-45",
    "1e400",
    "-1e400",
    "NaN",
    "Infinity",
    "-Infinity",
    "4294967296",
    "-4294967296",
    "18446744073709551616",
    "0.5",
    "1e6",
    "1e-6",
    "\"x\"",
    "[]",
    "{}",
    "null",
    "true",
    "[1]",
    "[1, 2]",
    "[0, 0, 0]",
    "[1e30, 1e30, 1e30]",
    "[1, 2, 3, 4]",
];

const KEYS: &[&str] = &[
    "camera",
    "medium",
    "lights",
    "surfaces",
    "type",
    "position",
    "radius",
    "file",
    "resolution",
    "g",
    "phase",
    "sigma_s",
    "sigma_a",
    "bounds",
    "corner",
    "edge_u",
    "edge_v",
    "radiance",
    "albedo",
    "intensity",
    "angle_deg",
    "direction",
    "center",
    "min",
    "max",
    "version",
    "fov_deg",
    "up",
    "look_at",
];

const TYPES: &[&str] = &[
    "quad",
    "sphere",
    "mesh",
    "point",
    "spot",
    "hg",
    "isotropic",
    "triangle",
    "box",
    "",
];

/// Byte offsets of the number tokens of `s`.
fn numbers(s: &str) -> Vec<(usize, usize)> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit()) {
            let start = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'-' | b'+')) {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

fn pick<'a>(rng: &mut Rng, xs: &[&'a str]) -> &'a str {
    xs[(rng.next_u32() as usize) % xs.len()]
}

/// A char boundary at or before `i`.
fn floor_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Deletes up to `max` bytes of `s` from `at` (a char boundary).
fn delete_span(rng: &mut Rng, s: &mut String, at: usize, max: usize) {
    let end = floor_boundary(s, at + (rng.next_u32() as usize) % max);
    s.replace_range(at..end, "");
}

/// Repeats up to `max` bytes of `s` from `at` (a char boundary) in place.
fn duplicate_span(rng: &mut Rng, s: &mut String, at: usize, max: usize) {
    let end = floor_boundary(s, at + (rng.next_u32() as usize) % max);
    let span = s[at..end].to_owned();
    s.insert_str(at, &span);
}

fn mutate(rng: &mut Rng, text: &str, obj: bool) -> String {
    let mut s = text.to_owned();
    let steps = 1 + rng.next_u32() % 3;
    for _ in 0..steps {
        let len = s.len().max(1);
        let at = floor_boundary(&s, (rng.next_u32() as usize) % len);
        match rng.next_u32() % 8 {
            0..=2 => {
                let nums = numbers(&s);
                if nums.is_empty() {
                    continue;
                }
                let (a, b) = nums[(rng.next_u32() as usize) % nums.len()];
                let v = if obj {
                    // OBJ numbers: extremes and out-of-range indices.
                    pick(
                        rng,
                        &["0", "-1", "-7", "99", "1e38", "nan", "inf", "4294967296", "1e-45", "x"],
                    )
                } else {
                    pick(rng, EXTREMES)
                };
                s.replace_range(a..b, v);
            }
            3 => delete_span(rng, &mut s, at, 40),
            4 => duplicate_span(rng, &mut s, at, 60),
            5 => s.truncate(at),
            6 if !obj => {
                // Swap a quoted word for a key or a type name.
                let words: Vec<(usize, usize)> = s
                    .match_indices('"')
                    .map(|(i, _)| i)
                    .collect::<Vec<_>>()
                    .chunks(2)
                    .filter(|c| c.len() == 2)
                    .map(|c| (c[0] + 1, c[1]))
                    .collect();
                if words.is_empty() {
                    continue;
                }
                let (a, b) = words[(rng.next_u32() as usize) % words.len()];
                let w = if rng.next_u32().is_multiple_of(2) {
                    pick(rng, KEYS)
                } else {
                    pick(rng, TYPES)
                };
                s.replace_range(a..b, w);
            }
            6 => {
                let line = pick(
                    rng,
                    &[
                        "f 1 2",
                        "f 1 2 3 4 5",
                        "f 0 0 0",
                        "v 1",
                        "vn",
                        "f -1 -2 -3",
                        "o x",
                        "mtllib nope.mtl",
                    ],
                );
                s.insert_str(at, &format!("\n{line}\n"));
            }
            _ => {
                let bytes: String = (0..1 + rng.next_u32() % 4)
                    .map(|_| {
                        pick(
                            rng,
                            &["{", "}", "[", "]", ",", ":", "\"", "\\", "\u{0}", "é", "\n", "/*", "//"],
                        )
                    })
                    .collect();
                s.insert_str(at, &bytes);
            }
        }
    }
    s
}

/// Renders a loaded scene at 4×4 with pt and with planes; every pixel must be finite.
fn render_small(loaded: &mut psurf::scene_file::LoadedScene) -> Result<(), String> {
    loaded.scene.camera.width = 4;
    loaded.scene.camera.height = 4;
    let pt = PtConfig::new(PathClass::All, 4);
    for settings in [
        RenderSettings::pt(pt, 1, 0),
        photon_settings(PtConfig::new(PathClass::Medium, 4), "planes", Combine::Mis, 20, 1),
    ] {
        let (img, _) = render(loaded, &settings).map_err(|e| e.to_string())?;
        if let Some(p) = img.pixels.iter().flatten().find(|v| !v.is_finite()) {
            return Err(format!("non-finite pixel {p}"));
        }
    }
    Ok(())
}

/// `PSURF_FUZZ_SECS` (default 3) and `PSURF_FUZZ_SEED` (default 1).
fn fuzz_settings() -> (f64, u64) {
    let secs = std::env::var("PSURF_FUZZ_SECS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3.0);
    let seed = std::env::var("PSURF_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    (secs, seed)
}

/// Runs cases for `secs` seconds: `case` makes one (its description for
/// messages, and what loading it gave), which must not panic; an error
/// must name one of the files in `names`; every tenth scene that loads is
/// rendered by [`render_small`]. Returns (cases, loaded).
fn fuzz_loop(
    label: &str,
    secs: f64,
    names: &[&str],
    mut case: impl FnMut(
        u64,
    ) -> (
        String,
        std::thread::Result<Result<psurf::scene_file::LoadedScene, psurf::SceneError>>,
    ),
) -> (u64, u64) {
    let start = Instant::now();
    let budget = Duration::from_secs_f64(secs);
    let (mut cases, mut loaded_ok, mut rendered) = (0u64, 0u64, 0u64);
    while start.elapsed() < budget {
        cases += 1;
        let (what, result) = case(cases);
        let loaded = match result {
            Err(_) => panic!("the loader panicked: {what}"),
            Ok(Err(e)) => {
                let msg = e.to_string();
                assert!(
                    names.iter().any(|n| msg.contains(n)),
                    "error does not name the file: {msg}\n{what}"
                );
                continue;
            }
            Ok(Ok(l)) => l,
        };
        loaded_ok += 1;
        if loaded_ok % 10 == 1 {
            let mut loaded = loaded;
            match catch_unwind(AssertUnwindSafe(|| render_small(&mut loaded))) {
                Err(_) => panic!("rendering panicked: {what}"),
                Ok(Err(e)) => panic!("rendering failed ({e}): {what}"),
                Ok(Ok(())) => rendered += 1,
            }
        }
    }
    eprintln!(
        "{label}: {cases} cases in {:.1} s ({loaded_ok} loaded, {rendered} rendered)",
        start.elapsed().as_secs_f64()
    );
    (cases, loaded_ok)
}

#[test]
fn scene_loader_and_obj_survive_mutations() {
    let (secs, seed) = fuzz_settings();
    let dir = psurf_tests::scratch(&format!("fuzz-{seed}"));
    let mut seeds: Vec<&str> = BUILTIN.iter().map(|b| b.2).collect();
    seeds.push(MESH_SCENE);
    let mut rng = Rng::new(seed, 0);
    let (cases, _) = fuzz_loop(&format!("fuzz, seed {seed}"), secs, &["fuzz.json", "m.obj"], |k| {
        let base = seeds[(rng.next_u32() as usize) % seeds.len()];
        let mutate_obj = base == MESH_SCENE && rng.next_u32().is_multiple_of(2);
        let (scene_text, obj_text) = if mutate_obj {
            (base.to_owned(), mutate(&mut rng, OBJ, true))
        } else {
            (mutate(&mut rng, base, false), OBJ.to_owned())
        };
        std::fs::write(dir.join("m.obj"), &obj_text).unwrap();
        let what = format!("seed {seed}, case {k}:\n--- scene\n{scene_text}\n--- obj\n{obj_text}");
        (
            what,
            catch_unwind(AssertUnwindSafe(|| load_str("fuzz.json", &scene_text, &dir))),
        )
    });
    let _ = std::fs::remove_dir_all(&dir);
    assert!(cases > 100);
}

/// XML mutations: numbers replaced by extremes, spans deleted, duplicated
/// or truncated, attribute values swapped for Mitsuba's element types and
/// property names, markup inserted.
fn mutate_xml(rng: &mut Rng, text: &str) -> String {
    const VALUES: &[&str] = &[
        "rectangle",
        "cube",
        "sphere",
        "disk",
        "obj",
        "ply",
        "diffuse",
        "twosided",
        "null",
        "area",
        "point",
        "spot",
        "homogeneous",
        "hg",
        "isotropic",
        "perspective",
        "hdrfilm",
        "box",
        "volpath",
        "to_world",
        "radiance",
        "intensity",
        "sigma_t",
        "albedo",
        "scale",
        "reflectance",
        "interior",
        "medium",
        "fov",
        "fov_axis",
        "max_depth",
        "filename",
        "m.obj",
        "missing.obj",
        "$x",
        "",
        "nan",
        "-inf",
        "1e39",
        "-1",
    ];
    const MARKUP: &[&str] = &[
        "<",
        ">",
        "/>",
        "</shape>",
        "<shape type=\"cube\">",
        "<ref id=\"x\"/>",
        "<include filename=\"x.xml\"/>",
        "&",
        "&amp;",
        "\"",
        "<!--",
        "-->",
        "<default name=\"x\" value=\"1\"/>",
        "<transform name=\"to_world\">",
        "<rotate angle=\"90\"/>",
        "<matrix value=\"1 2 3\"/>",
        "é",
        "\u{0}",
    ];
    let mut s = text.to_owned();
    for _ in 0..1 + rng.next_u32() % 3 {
        let len = s.len().max(1);
        let at = floor_boundary(&s, (rng.next_u32() as usize) % len);
        match rng.next_u32() % 7 {
            0..=1 => {
                let nums = numbers(&s);
                if nums.is_empty() {
                    continue;
                }
                let (a, b) = nums[(rng.next_u32() as usize) % nums.len()];
                let v = pick(
                    rng,
                    &[
                        "0",
                        "-0",
                        "-1",
                        "1e38",
                        "1e400",
                        "nan",
                        "inf",
                        "-inf",
                        "1e-45",
                        "x",
                        "4294967296",
                        "0.5",
                    ],
                );
                s.replace_range(a..b, v);
            }
            2 => delete_span(rng, &mut s, at, 40),
            3 => duplicate_span(rng, &mut s, at, 80),
            4 => s.truncate(at),
            5 => {
                let quotes: Vec<usize> = s.match_indices('"').map(|(i, _)| i).collect();
                let words: Vec<(usize, usize)> = quotes
                    .chunks(2)
                    .filter(|c| c.len() == 2)
                    .map(|c| (c[0] + 1, c[1]))
                    .collect();
                if words.is_empty() {
                    continue;
                }
                let (a, b) = words[(rng.next_u32() as usize) % words.len()];
                s.replace_range(a..b, pick(rng, VALUES));
            }
            _ => s.insert_str(at, pick(rng, MARKUP)),
        }
    }
    s
}

/// The Mitsuba 3 XML and PLY loaders under the same regime: built-in
/// scenes as `psurf convert` writes them and a scene of every supported
/// shape, mutated (or its ASCII and binary PLY meshes mutated); never a panic, every error names the file, every tenth scene
/// that loads renders finite pixels. `PSURF_FUZZ_SECS` and
/// `PSURF_FUZZ_SEED` as above.
#[test]
fn xml_and_ply_loaders_survive_mutations() {
    let (secs, seed) = fuzz_settings();
    let dir = psurf_tests::scratch(&format!("fuzz-xml-{seed}"));
    std::fs::write(dir.join("m.obj"), OBJ).unwrap();
    let mut ply_binary = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.5]] {
        for c in v {
            ply_binary.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in [[0u32, 1, 2], [1, 3, 2]] {
        ply_binary.push(3);
        for i in f {
            ply_binary.extend_from_slice(&i.to_le_bytes());
        }
    }
    let mut seeds = Vec::new();
    for (name, _, _) in BUILTIN {
        let loaded = psurf::scene_file::load(&format!("builtin:{name}")).unwrap();
        let path = dir.join(format!("{name}.xml"));
        psurf::convert::write(&loaded, &path).unwrap();
        seeds.push(std::fs::read_to_string(&path).unwrap());
    }
    seeds.push(
        r#"<scene version="3.0.0">
    <default name="r" value="0.5"/>
    <integrator type="volpath"><integer name="max_depth" value="5"/></integrator>
    <medium type="homogeneous" id="fog"><rgb name="sigma_t" value="0.5, 0.6, 0.7"/><float name="albedo" value="0.8"/>
        <phase type="hg"><float name="g" value="0.4"/></phase></medium>
    <sensor type="perspective"><float name="fov" value="50"/><ref name="medium" id="fog"/>
        <transform name="to_world"><lookat origin="0, 1, 3" target="0, 1, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
    <emitter type="point"><point name="position" x="0" y="1.5" z="0"/><rgb name="intensity" value="3"/></emitter>
    <emitter type="spot"><float name="cutoff_angle" value="30"/><float name="beam_width" value="30"/>
        <transform name="to_world"><lookat origin="0, 2, 0" target="0, 0, 0" up="0, 0, 1"/></transform></emitter>
    <shape type="rectangle"><transform name="to_world"><scale value="2"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.4, 0.3"/></bsdf></bsdf></shape>
    <shape type="sphere"><point name="center" x="0.5" y="0.5" z="0"/><float name="radius" value="$r"/></shape>
    <shape type="disk"><transform name="to_world"><translate y="1.9"/></transform>
        <emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>
    <shape type="obj"><string name="filename" value="m.obj"/><boolean name="flip_normals" value="true"/></shape>
    <shape type="ply"><string name="filename" value="a.ply"/></shape>
    <shape type="ply"><string name="filename" value="b.ply"/><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
    <shape type="cube"><transform name="to_world"><matrix value="1 0 0 0 0 1 0 1 0 0 1 0 0 0 0 1"/></transform>
        <bsdf type="null"/><ref name="interior" id="fog"/></shape>
</scene>"#
            .to_owned(),
    );
    let mut rng = Rng::new(seed, 1);
    let names = ["fuzz.xml", ".obj", ".ply", ".xml"];
    let (cases, loaded_ok) = fuzz_loop(&format!("xml fuzz, seed {seed}"), secs, &names, |k| {
        let base = &seeds[(rng.next_u32() as usize) % seeds.len()];
        // The PLY files: an ASCII one mutated like an OBJ, a binary one with
        // bytes replaced or cut; otherwise the scene text is mutated.
        let (text, ascii, binary) = match rng.next_u32() % 4 {
            0 => (base.clone(), mutate(&mut rng, PLY_ASCII, true), ply_binary.clone()),
            1 => {
                let mut b = ply_binary.clone();
                for _ in 0..1 + rng.next_u32() % 4 {
                    let i = (rng.next_u32() as usize) % b.len().max(1);
                    match rng.next_u32() % 3 {
                        0 if i < b.len() => b[i] = rng.next_u32() as u8,
                        1 => b.truncate(i),
                        _ => b.insert(i.min(b.len()), rng.next_u32() as u8),
                    }
                }
                (base.clone(), PLY_ASCII.to_owned(), b)
            }
            _ => (mutate_xml(&mut rng, base), PLY_ASCII.to_owned(), ply_binary.clone()),
        };
        std::fs::write(dir.join("a.ply"), &ascii).unwrap();
        std::fs::write(dir.join("b.ply"), &binary).unwrap();
        let what = format!("seed {seed}, case {k}:\n--- scene\n{text}\n--- a.ply\n{ascii}\n--- b.ply\n{binary:?}");
        (
            what,
            catch_unwind(AssertUnwindSafe(|| psurf::mitsuba::load_str("fuzz.xml", &text, &dir))),
        )
    });
    let _ = std::fs::remove_dir_all(&dir);
    assert!(cases > 100 && loaded_ok > 0, "{cases} cases, {loaded_ok} loaded");
}
