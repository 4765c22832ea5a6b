//! Mitsuba 3 XML scenes: each supported element and transform read into the
//! same scene as its JSON twin, and each unsupported element named with its
//! file, line and column.

use glam::Vec3;
use psurf::scene_file::LoadedScene;
use psurf_core::geometry::Shape;
use psurf_core::light::Light;
use psurf_core::pt::{PathClass, PtConfig};
use std::path::Path;

/// fog-spot (cli/scenes/fog-spot.json) at 32x32, written as Mitsuba's
/// documentation writes scenes: defaults and `$` substitution, a BSDF and a
/// medium by reference, lookat, scale, rotate and translate.
const FOG_SPOT: &str = r#"<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <default name="res" value="32"/>
    <default name="spp" value="64"/>
    <integrator type="volpath">
        <integer name="max_depth" value="9"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="y"/>
        <float name="near_clip" value="1e-6"/>
        <transform name="to_world">
            <lookat origin="0, 1.1, 3.8" target="0, 0.8, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
    </sensor>
    <emitter type="spot">
        <rgb name="intensity" value="20"/>
        <float name="cutoff_angle" value="25"/>
        <float name="beam_width" value="25"/>
        <transform name="to_world">
            <lookat origin="0, 1.9, 0" target="0, 0, 0" up="0, 0, 1"/>
        </transform>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="floor"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1.5" y="1" z="1.5"/>
            <translate y="1"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <bsdf type="twosided" id="floor">
        <bsdf type="diffuse">
            <spectrum name="reflectance" value="0.6"/>
        </bsdf>
    </bsdf>
    <medium type="homogeneous" id="fog">
        <rgb name="sigma_t" value="0.11, 0.11, 0.11"/>
        <float name="scale" value="5"/>
        <float name="albedo" value="0.9090909090909091"/>
        <phase type="hg">
            <float name="g" value="0.3"/>
        </phase>
    </medium>
</scene>
"#;

fn xml(text: &str) -> Result<LoadedScene, String> {
    psurf::mitsuba::load_str("scene.xml", text, Path::new(".")).map_err(|e| e.to_string())
}

fn json_fog_spot() -> LoadedScene {
    let text = psurf::scene_file::builtin_text("fog-spot")
        .unwrap()
        .replace("[256, 256]", "[32, 32]");
    psurf::scene_file::load_str("fog-spot.json", &text, Path::new(".")).unwrap()
}

fn close(a: Vec3, b: Vec3, what: &str) {
    assert!(
        (a - b).abs().max_element() <= 1e-5 * (1.0 + a.abs().max_element()),
        "{what}: XML {a} vs JSON {b}"
    );
}

/// A quad or triangle's front normal (area-weighted) and its bounds.
fn footprint(s: &Shape) -> (Vec3, Vec3, Vec3) {
    let b = s.bounds();
    let n = match *s {
        Shape::Quad { edge_u, edge_v, .. } => edge_u.cross(edge_v),
        Shape::Triangle { p } => (p[1] - p[0]).cross(p[2] - p[0]) * 0.5,
        Shape::Sphere { .. } => Vec3::ZERO,
    };
    (n, b.min, b.max)
}

/// Path-traced passes of `scene` (4 spp each, seeds `seed0 + k`).
fn passes_pt(scene: &LoadedScene, seed0: u64) -> psurf_tests::PassStats {
    psurf_tests::render_passes(scene, PtConfig::new(PathClass::All, 8), 4, 12, seed0)
}

/// The XML fog-spot is the JSON fog-spot: camera rays, light, medium and
/// floor agree to f32 rounding, the render hints are read, and path-traced
/// images of each for the same seeds agree on the mean and each quadrant
/// within 4 standard errors, and on the mean within 0.1% (the same seeds
/// follow the same paths until a last-bit difference of the geometry sends
/// one elsewhere; independent seeds differ by 5% here, 2.6 s.e.).
#[test]
fn xml_scene_matches_its_json_twin() {
    let a = xml(FOG_SPOT).unwrap();
    let b = json_fog_spot();
    assert_eq!(a.render.max_bounces, Some(8), "max_depth 9");
    assert_eq!(a.render.spp, Some(64), "sample_count $spp");
    let (ca, cb) = (&a.scene.camera, &b.scene.camera);
    assert_eq!((ca.width, ca.height), (32, 32));
    for (x, y) in [(0.0, 0.0), (16.0, 16.0), (32.0, 0.0), (3.5, 29.25)] {
        let (ra, rb) = (ca.ray(x, y), cb.ray(x, y));
        close(ra.o, rb.o, "camera ray origin");
        close(ra.d, rb.d, &format!("camera ray direction at ({x}, {y})"));
    }
    match (&a.scene.lights[..], &b.scene.lights[..]) {
        (
            [
                Light::Spot {
                    position: pa,
                    direction: da,
                    intensity: ia,
                    cos_cone: ka,
                    ..
                },
            ],
            [
                Light::Spot {
                    position: pb,
                    direction: db,
                    intensity: ib,
                    cos_cone: kb,
                    ..
                },
            ],
        ) => {
            close(*pa, *pb, "spot position");
            close(*da, *db, "spot direction");
            close(*ia, *ib, "spot intensity");
            assert!((ka - kb).abs() < 1e-6, "spot cone {ka} vs {kb}");
        }
        other => panic!("lights differ: {other:?}"),
    }
    let (ma, mb) = (a.scene.medium.as_ref().unwrap(), b.scene.medium.as_ref().unwrap());
    close(ma.sigma_s, mb.sigma_s, "sigma_s");
    close(ma.sigma_a, mb.sigma_a, "sigma_a");
    assert_eq!(format!("{:?}", ma.phase), format!("{:?}", mb.phase));
    let (ba, bb) = (ma.bounds.unwrap(), mb.bounds.unwrap());
    close(ba.min, bb.min, "medium box min");
    close(ba.max, bb.max, "medium box max");
    assert_eq!(a.scene.surfaces.len(), 1);
    let (fa, fb) = (
        footprint(&a.scene.surfaces[0].shape),
        footprint(&b.scene.surfaces[0].shape),
    );
    close(fa.0, fb.0, "floor normal x area");
    close(fa.1, fb.1, "floor min");
    close(fa.2, fb.2, "floor max");
    assert_eq!(
        format!("{:?}", a.scene.surfaces[0].material),
        format!("{:?}", b.scene.surfaces[0].material)
    );
    let (pa, pb) = (passes_pt(&a, 100), passes_pt(&b, 100));
    psurf_tests::assert_regions_agree(&pa, &pb, "XML vs JSON fog-spot, seed 100");
    let (ma, mb) = (pa.regions()[0].0, pb.regions()[0].0);
    assert!((ma - mb).abs() <= 1e-3 * mb, "image means: XML {ma}, JSON {mb}");
}

fn temp_dir(name: &str) -> psurf_tests::Scratch {
    psurf_tests::scratch(&format!("mitsuba-{name}"))
}

/// Rectangles and cubes as area lights and surfaces, an OBJ and a disk
/// under a transform, includes, a point light by position and by
/// to_world, and the sensor inside an unbounded medium.
#[test]
fn shapes_lights_includes_and_matrices() {
    let dir = temp_dir("shapes");
    std::fs::write(dir.join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        dir.join("lights.xml"),
        r#"<scene version="3.0.0">
    <emitter type="point">
        <point name="position" x="0" y="2" z="0"/>
        <rgb name="intensity" value="1, 2, 3"/>
    </emitter>
    <emitter type="point">
        <transform name="to_world"><translate x="1" y="2" z="3"/></transform>
    </emitter>
</scene>"#,
    )
    .unwrap();
    let text = r#"<scene version="3.0.0">
    <include filename="lights.xml"/>
    <medium type="homogeneous" id="air">
        <float name="sigma_t" value="0.01"/>
        <rgb name="albedo" value="0.5, 0.5, 0.5"/>
    </medium>
    <sensor type="perspective">
        <float name="fov" value="90"/>
        <ref name="medium" id="air"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="10"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.25"/><translate z="-1"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="rectangle">
        <boolean name="flip_normals" value="true"/>
        <emitter type="area"><float name="radiance" value="2"/></emitter>
    </shape>
    <shape type="cube">
        <transform name="to_world"><matrix value="2 0 0 1  0 1 0 0  0 0 1 0  0 0 0 1"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25"/></bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="tri.obj"/>
        <transform name="to_world"><rotate z="1" angle="90"/></transform>
    </shape>
    <shape type="disk">
        <transform name="to_world"><scale value="2"/></transform>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0" z="1"/>
        <float name="radius" value="0.5"/>
        <transform name="to_world"><scale value="2"/></transform>
    </shape>
</scene>"#;
    let s = psurf::mitsuba::load_str("scene.xml", text, &dir).unwrap();
    let sc = &s.scene;
    // The sensor's medium without a box: unbounded, the camera in it.
    let m = sc.medium.as_ref().unwrap();
    assert!(m.bounds.is_none());
    close(m.sigma_s, Vec3::splat(0.005), "sigma_s = albedo x sigma_t");
    // fov 90 along x (the default axis) on a 2:1 film: tan(v/2) = 1/2.
    let r = sc.camera.ray(10.0, 0.0);
    close(r.d, Vec3::new(0.0, 0.5, -1.0).normalize(), "top edge ray (fov_axis x)");
    // Lights in file order: the include's two points, then the area lights.
    match &sc.lights[..] {
        [
            Light::Point {
                position: p0,
                intensity: i0,
            },
            Light::Point {
                position: p1,
                intensity: i1,
            },
            Light::Area(a),
            Light::Area(b),
        ] => {
            close(*p0, Vec3::new(0.0, 2.0, 0.0), "point position");
            close(*i0, Vec3::new(1.0, 2.0, 3.0), "point intensity");
            close(*p1, Vec3::new(1.0, 2.0, 3.0), "point to_world");
            close(*i1, Vec3::ONE, "default intensity");
            close(a.radiance, Vec3::splat(4.0), "area radiance");
            let (n, lo, hi) = footprint(&a.shapes[0]);
            close(n, Vec3::new(0.0, 0.0, 0.5), "rectangle front along +z, area 0.5");
            close(lo, Vec3::new(-0.5, -0.25, -1.0), "rectangle min");
            close(hi, Vec3::new(0.5, 0.25, -1.0), "rectangle max");
            let (n, _, _) = footprint(&b.shapes[0]);
            close(n, Vec3::new(0.0, 0.0, -4.0), "flip_normals: front along -z");
        }
        other => panic!("lights: {other:?}"),
    }
    // The cube's six faces (x scaled by 2 and moved by 1 through a matrix),
    // each facing out; then the OBJ's triangle turned 90 degrees about z;
    // then the disk's fan; then the sphere.
    let faces: Vec<_> = sc.surfaces[..6].iter().map(|p| footprint(&p.shape)).collect();
    for (n, lo, hi) in &faces {
        let c = (*lo + *hi) * 0.5;
        assert!(
            n.dot(c - Vec3::new(1.0, 0.0, 0.0)) > 0.0,
            "cube face {n} at {c} faces inwards"
        );
    }
    let lo = faces.iter().fold(Vec3::INFINITY, |a, f| a.min(f.1));
    let hi = faces.iter().fold(Vec3::NEG_INFINITY, |a, f| a.max(f.2));
    close(lo, Vec3::new(-1.0, -1.0, -1.0), "cube min");
    close(hi, Vec3::new(3.0, 1.0, 1.0), "cube max");
    let total: f32 = faces.iter().map(|(n, _, _)| n.length()).sum();
    assert!((total - 2.0 * (8.0 + 8.0 + 4.0)).abs() < 1e-4, "cube area {total}");
    assert_eq!(
        format!("{:?}", sc.surfaces[0].material),
        format!("{:?}", psurf_core::scene::Material::Diffuse(Vec3::splat(0.25)))
    );
    let Shape::Triangle { p } = sc.surfaces[6].shape else {
        panic!("OBJ triangle")
    };
    close(p[1], Vec3::new(0.0, 1.0, 0.0), "OBJ vertex 2 rotated");
    close(p[2], Vec3::new(-1.0, 0.0, 0.0), "OBJ vertex 3 rotated");
    let disk = &sc.surfaces[7..7 + psurf::mitsuba::DISK_SEGMENTS];
    let area: f32 = disk.iter().map(|p| p.shape.area()).sum();
    assert!(
        (area - 4.0 * std::f32::consts::PI).abs() < 1e-3 * area,
        "disk area {area}"
    );
    assert!(disk.iter().all(|p| footprint(&p.shape).0.z > 0.0), "disk faces +z");
    match sc.surfaces.last().unwrap().shape {
        Shape::Sphere { center, radius } => {
            close(center, Vec3::new(0.0, 0.0, 2.0), "sphere centre under to_world");
            assert!((radius - 1.0).abs() < 1e-6);
        }
        ref s => panic!("sphere: {s:?}"),
    }
    // A plain diffuse (one-sided in Mitsuba) is warned about once.
    assert_eq!(
        s.warnings.iter().filter(|w| w.contains("one-sided")).count(),
        1,
        "{:?}",
        s.warnings
    );
}

/// What is not supported, and what is malformed, is named with the file,
/// line and column and the element; nothing loads.
#[test]
fn unsupported_and_bad_elements_are_named() {
    let base = |body: &str| {
        format!(
            r#"<scene version="3.0.0">
    <sensor type="perspective"/>
    <emitter type="point"/>
{body}
</scene>"#
        )
    };
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "rough",
            r#"    <shape type="rectangle"><bsdf type="roughconductor"/></shape>"#,
            &[
                "scene.xml:4:",
                "<bsdf type=\"roughconductor\">",
                "not support",
                "diffuse",
            ],
        ),
        (
            "envmap",
            r#"    <emitter type="envmap"/>"#,
            &["scene.xml:4:5", "<emitter type=\"envmap\">"],
        ),
        (
            "texture",
            r#"    <shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"/></bsdf></shape>"#,
            &["<texture type=\"bitmap\">", "constant colour"],
        ),
        (
            "heterogeneous",
            r#"    <medium type="heterogeneous" id="m"/>"#,
            &["<medium type=\"heterogeneous\">", "homogeneous"],
        ),
        (
            "smooth spot",
            r#"    <emitter type="spot"><float name="cutoff_angle" value="30"/></emitter>"#,
            &["beam_width 22.5", "smooth falloff"],
        ),
        (
            "rotated box",
            r#"    <medium type="homogeneous" id="m"/>
    <shape type="cube"><transform name="to_world"><rotate y="1" angle="30"/></transform><bsdf type="null"/><ref name="interior" id="m"/></shape>"#,
            &["axis-aligned medium cube"],
        ),
        (
            "two media",
            r#"    <medium type="homogeneous" id="a"/>
    <medium type="homogeneous" id="b"/>
    <shape type="cube"><bsdf type="null"/><ref name="interior" id="a"/></shape>
    <shape type="cube"><transform name="to_world"><translate x="5"/></transform><bsdf type="null"/><ref name="interior" id="b"/></shape>"#,
            &["scene.xml:7:", "a second medium \"b\""],
        ),
        (
            "unknown ref",
            r#"    <shape type="rectangle"><ref id="nothing"/></shape>"#,
            &["scene.xml:4:", "id \"nothing\""],
        ),
        (
            "unknown property",
            r#"    <shape type="rectangle"><float name="wobble" value="1"/></shape>"#,
            &["`wobble`", "<shape type=\"rectangle\">"],
        ),
        (
            "missing ply",
            r#"    <shape type="ply"><string name="filename" value="a.ply"/></shape>"#,
            &["scene.xml:4:", "a.ply", "cannot be read"],
        ),
        (
            "unknown shape",
            r#"    <shape type="cylinder"/>"#,
            &["<shape type=\"cylinder\">", "ply"],
        ),
        (
            "negative sigma_t",
            r#"    <medium type="homogeneous" id="m"><float name="sigma_t" value="-1"/></medium>"#,
            &["scene.xml:4:", ">= 0"],
        ),
        (
            "nan",
            r#"    <shape type="sphere"><float name="radius" value="nan"/></shape>"#,
            &["finite number", "\"nan\""],
        ),
        (
            "undefined parameter",
            r#"    <shape type="sphere"><float name="radius" value="$r"/></shape>"#,
            &["$r", "<default"],
        ),
        (
            "missing mesh",
            r#"    <shape type="obj"><string name="filename" value="missing.obj"/></shape>"#,
            &["scene.xml:4:", "missing.obj", "cannot be read"],
        ),
        (
            "malformed",
            r#"    <shape type="sphere">"#,
            &["scene.xml:", "malformed XML"],
        ),
        ("unknown top", r#"    <shapegroup id="g"/>"#, &["<shapegroup>"]),
    ];
    for (what, body, says) in cases {
        let msg = match xml(&base(body)) {
            Ok(_) => panic!("{what}: loaded without error"),
            Err(e) => e,
        };
        for s in *says {
            assert!(msg.contains(s), "{what}: message does not say {s:?}: {msg}");
        }
    }
    // An include cycle.
    let dir = temp_dir("cycle");
    std::fs::write(
        dir.join("a.xml"),
        r#"<scene version="3.0.0"><include filename="b.xml"/></scene>"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("b.xml"),
        r#"<scene version="3.0.0"><include filename="a.xml"/></scene>"#,
    )
    .unwrap();
    let e = psurf::mitsuba::load(dir.join("a.xml").to_str().unwrap(), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("include cycle") && e.contains("b.xml:1:"), "{e}");
    // No sensor, no emitter.
    let e = xml(r#"<scene version="3.0.0"><emitter type="point"/></scene>"#).unwrap_err();
    assert!(e.contains("no sensor"), "{e}");
    let e = xml(r#"<scene version="3.0.0"><sensor type="perspective"/></scene>"#).unwrap_err();
    assert!(e.contains("at least one emitter"), "{e}");
}

fn render_pt(scene: &LoadedScene, spp: u32, seed: u64) -> psurf::render::Image {
    let settings = psurf::render::RenderSettings {
        threads: 2,
        ..psurf::render::RenderSettings::pt(PtConfig::new(PathClass::All, 6), spp, seed)
    };
    psurf::render::render(scene, &settings).unwrap().0
}

/// `psurf convert` of each built-in scene to XML reads back as the same
/// scene: the camera's rays, the lights and the surfaces bit for bit, the
/// medium's coefficients to f32 rounding (Mitsuba's sigma_t and albedo
/// hold sigma_s + sigma_a and their ratio) and its box 1e-4 larger (so that
/// Mitsuba sees walls on its faces inside the medium); a render for the
/// same seed has the same mean within 0.1%. The XML converted once more to
/// JSON renders bit for bit the XML's image.
#[test]
fn builtin_scenes_round_trip_through_xml_and_json() {
    let dir = temp_dir("convert");
    for (name, _, _) in psurf::scene_file::BUILTIN {
        let spec = format!("builtin:{name}");
        let original = psurf::scene_file::load(&spec).unwrap();
        let xml_path = dir.join(format!("{name}.xml"));
        psurf::convert::write(&original, &xml_path).unwrap();
        let from_xml = psurf::scene_file::load(xml_path.to_str().unwrap()).unwrap();
        assert!(from_xml.warnings.is_empty(), "{name}: {:?}", from_xml.warnings);
        let (o, x) = (&original.scene, &from_xml.scene);
        assert_eq!(o.camera, x.camera, "{name}: camera");
        assert_eq!(format!("{:?}", o.lights), format!("{:?}", x.lights), "{name}: lights");
        assert_eq!(
            format!("{:?}", o.surfaces),
            format!("{:?}", x.surfaces),
            "{name}: surfaces"
        );
        let (mo, mx) = (o.medium.as_ref().unwrap(), x.medium.as_ref().unwrap());
        for (u, v, what) in [(mo.sigma_s, mx.sigma_s, "sigma_s"), (mo.sigma_a, mx.sigma_a, "sigma_a")] {
            assert!(
                (u - v).abs().max_element() <= 4.0 * f32::EPSILON * (u + v).max_element(),
                "{name}: {what} {u} vs {v}"
            );
        }
        assert_eq!(format!("{:?}", mo.phase), format!("{:?}", mx.phase));
        if let (Some(bo), Some(bx)) = (mo.bounds, mx.bounds) {
            let grow = 0.5 * (bo.max - bo.min) * psurf::convert::XML_BOX_MARGIN;
            close(bx.min, bo.min - grow, "box min");
            close(bx.max, bo.max + grow, "box max");
        } else {
            assert_eq!(mo.bounds.is_some(), mx.bounds.is_some(), "{name}: bounds");
        }
        let json_path = dir.join(format!("{name}.json"));
        psurf::convert::write(&from_xml, &json_path).unwrap();
        let from_json = psurf::scene_file::load(json_path.to_str().unwrap()).unwrap();
        let (a, b, c) = (
            render_pt(&original, 2, 9),
            render_pt(&from_xml, 2, 9),
            render_pt(&from_json, 2, 9),
        );
        let (ma, mb) = (a.mean(), b.mean());
        assert!(
            ma > 0.0 && (ma - mb).abs() <= 1e-3 * ma,
            "{name}: built-in mean {ma}, via XML {mb}"
        );
        assert_eq!(b.pixels, c.pixels, "{name}: XML and its JSON conversion differ");
    }
}

/// Triangle meshes and mesh lights go to OBJ files beside the JSON and come
/// back with the same triangles; the render hints go to its `render` object.
#[test]
fn meshes_and_hints_convert_to_json() {
    let dir = temp_dir("convert-mesh");
    std::fs::write(dir.join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let text = r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
        <sampler type="independent"><integer name="sample_count" value="3"/></sampler>
    </sensor>
    <shape type="cube"><emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter></shape>
    <shape type="obj"><string name="filename" value="tri.obj"/><bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.3"/></bsdf></bsdf></shape>
    <shape type="obj"><string name="filename" value="tri.obj"/><transform name="to_world"><translate z="1"/></transform></shape>
</scene>"#;
    let from_xml = psurf::mitsuba::load_str("m.xml", text, &dir).unwrap();
    let out = dir.join("m.json");
    let files = psurf::convert::write(&from_xml, &out).unwrap();
    assert_eq!(
        files.len(),
        4,
        "the JSON, the light's OBJ and two albedos' OBJs: {files:?}"
    );
    let back = psurf::scene_file::load(out.to_str().unwrap()).unwrap();
    assert_eq!(back.render, from_xml.render);
    assert_eq!(back.render.max_bounces, Some(3));
    assert_eq!(back.render.spp, Some(3));
    let area = |s: &LoadedScene| -> Vec<f32> { s.scene.surfaces.iter().map(|p| p.shape.area()).collect() };
    assert_eq!(area(&back), area(&from_xml));
    let (Light::Area(a), Light::Area(b)) = (&from_xml.scene.lights[0], &back.scene.lights[0]) else {
        panic!("area lights")
    };
    assert_eq!(a.radiance, b.radiance);
    let total = |l: &psurf_core::light::AreaLight| -> f32 { l.shapes.iter().map(Shape::area).sum() };
    assert!((total(a) - 24.0).abs() < 1e-4 && (total(b) - 24.0).abs() < 1e-4);
    assert_eq!(render_pt(&from_xml, 3, 1).pixels, render_pt(&back, 3, 1).pixels);
}

/// A quad and a triangle as OBJ, and as PLY in ASCII (with normals and an
/// extra element to read past), binary little endian and binary big
/// endian (double coordinates, int indices): the same triangles, bit for
/// bit, from `<shape type="ply">` and from a JSON mesh surface. A face
/// past the vertices is named.
#[test]
fn ply_meshes_match_the_obj() {
    let dir = temp_dir("ply");
    let v: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.5, 0.5, 0.7],
    ];
    let faces: [&[u32]; 2] = [&[0, 1, 2, 3], &[0, 1, 4]];
    let mut obj = String::new();
    for p in &v {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &faces {
        obj += "f";
        for i in *f {
            obj += &format!(" {}", i + 1);
        }
        obj += "\n";
    }
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    let mut ascii = String::from(
        "ply\nformat ascii 1.0\ncomment psurf test\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nelement face 2\nproperty list uchar int vertex_indices\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
    );
    for p in &v {
        ascii += &format!("{} {} {} 0\n", p[0], p[1], p[2]);
    }
    for f in &faces {
        ascii += &format!(
            "{} {}\n",
            f.len(),
            f.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
        );
    }
    ascii += "0 1\n";
    std::fs::write(dir.join("ascii.ply"), ascii).unwrap();
    for (file, format, big) in [
        ("le.ply", "binary_little_endian", false),
        ("be.ply", "binary_big_endian", true),
    ] {
        let mut b = format!(
            "ply\nformat {format} 1.0\nelement vertex 5\nproperty double x\nproperty double y\nproperty double z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        )
        .into_bytes();
        for p in &v {
            for c in p {
                let d = *c as f64;
                b.extend_from_slice(&if big { d.to_be_bytes() } else { d.to_le_bytes() });
            }
        }
        for f in &faces {
            b.push(f.len() as u8);
            for &i in *f {
                b.extend_from_slice(&if big {
                    (i as i32).to_be_bytes()
                } else {
                    (i as i32).to_le_bytes()
                });
            }
        }
        std::fs::write(dir.join(file), b).unwrap();
    }
    let scene = |shape: &str| {
        format!(
            r#"<scene version="3.0.0"><sensor type="perspective"/><emitter type="point"/>
    <shape type="{}"><string name="filename" value="{shape}"/><transform name="to_world"><translate x="2"/></transform></shape>
</scene>"#,
            if shape.ends_with(".ply") { "ply" } else { "obj" }
        )
    };
    let tris = |file: &str| -> Vec<String> {
        let s = psurf::mitsuba::load_str("s.xml", &scene(file), &dir).unwrap();
        s.scene.surfaces.iter().map(|p| format!("{:?}", p.shape)).collect()
    };
    let want = tris("m.obj");
    assert_eq!(want.len(), 3, "{want:?}");
    for file in ["ascii.ply", "le.ply", "be.ply"] {
        assert_eq!(tris(file), want, "{file}");
    }
    // The JSON loader reads PLY meshes too.
    let json = r#"{"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_deg": 40, "resolution": [4, 4]},
        "lights": [{"type": "point", "position": [0, 0, 3], "intensity": 1}],
        "surfaces": [{"type": "mesh", "file": "le.ply", "albedo": 0.5}]}"#;
    let j = psurf::scene_file::load_str("s.json", json, &dir).unwrap();
    assert_eq!(j.scene.surfaces.len(), 3);
    // Bad faces are named with the file.
    std::fs::write(
        dir.join("bad.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
    )
    .unwrap();
    let e = psurf::mitsuba::load_str("s.xml", &scene("bad.ply"), &dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("s.xml:2:") && e.contains("bad.ply") && e.contains("face 0 indexes vertex 7"),
        "{e}"
    );
    std::fs::write(dir.join("junk.ply"), "ply\nformat nonsense\n").unwrap();
    let e = psurf::mitsuba::load_str("s.xml", &scene("junk.ply"), &dir)
        .unwrap_err()
        .to_string();
    assert!(e.contains("junk.ply") && e.contains("header"), "{e}");
}

/// `--approximate`: each unsupported element gets its documented stand-in
/// and one warning naming it; without it the same file is refused.
#[test]
fn approximate_gives_stand_ins_with_warnings() {
    let dir = temp_dir("approx");
    // A 2x2 PNG, every pixel sRGB (188, 188, 188): linear 0.5029.
    psurf::output::write_png_rgb8(&dir.join("t.png"), 2, 2, &[188; 12]).unwrap();
    let text = r#"<scene version="3.0.0">
    <sensor type="perspective"/>
    <emitter type="envmap"><string name="filename" value="sky.exr"/></emitter>
    <emitter type="spot"><float name="cutoff_angle" value="30"/><float name="beam_width" value="20"/></emitter>
    <shape type="rectangle"><bsdf type="roughconductor"><rgb name="specular_reflectance" value="0.9"/><float name="alpha" value="0.1"/></bsdf></shape>
    <shape type="rectangle"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance"/></bsdf></shape>
    <shape type="rectangle"><bsdf type="twosided"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="t.png"/></texture></bsdf></bsdf></shape>
    <shape type="rectangle"><bsdf type="bumpmap"><texture type="bitmap"><string name="filename" value="t.png"/></texture><bsdf type="diffuse"><rgb name="reflectance" value="0.2"/></bsdf></bsdf></shape>
    <shape type="cylinder"/>
    <shape type="rectangle"><float name="wobble" value="1"/></shape>
    <shapegroup id="g"/>
</scene>"#;
    assert!(psurf::mitsuba::load_str("a.xml", text, &dir).is_err());
    let s = psurf::mitsuba::load_str_with("a.xml", text, &dir, true).unwrap();
    let notes: Vec<&String> = s.warnings.iter().filter(|w| w.contains("--approximate")).collect();
    for want in [
        "a.xml:3:5: <emitter type=\"envmap\">",
        "<emitter type=\"spot\">",
        "<bsdf type=\"roughconductor\">",
        "<texture type=\"checkerboard\">",
        "<texture type=\"bitmap\">",
        "<bsdf type=\"bumpmap\">",
        "<shape type=\"cylinder\">",
        "property `wobble`",
        "<shapegroup>",
    ] {
        assert!(
            notes.iter().any(|w| w.contains(want)),
            "no warning about {want}: {notes:#?}"
        );
    }
    // The envmap and the cylinder are dropped; the spot is hard-edged at 25 degrees.
    assert_eq!(s.scene.lights.len(), 1);
    let Light::Spot { cos_cone, .. } = s.scene.lights[0] else {
        panic!("spot")
    };
    assert!((cos_cone - 25f32.to_radians().cos()).abs() < 1e-6);
    assert_eq!(s.scene.surfaces.len(), 5, "{:?}", s.scene.surfaces);
    let a = |k: usize| match s.scene.surfaces[k].material {
        psurf_core::scene::Material::Diffuse(a) => a,
        ref m => panic!("{m:?}"),
    };
    close(
        a(0),
        Vec3::splat(0.9),
        "roughconductor: diffuse of its specular reflectance",
    );
    close(a(1), Vec3::splat(0.3), "checkerboard: mean of 0.4 and 0.2");
    close(a(2), Vec3::splat(0.502886), "bitmap: mean of its linear pixels");
    close(a(3), Vec3::splat(0.2), "bumpmap: its nested BSDF");
    close(a(4), Vec3::splat(0.5), "unknown property ignored, default BSDF");
}

/// The scene hash behind `merge`'s settings key and the cached `auto`
/// picks: equal for two loads of a scene, different when one triangle's
/// vertex moves by one ulp or one surface's albedo changes.
#[test]
fn scene_hash_sees_every_float() {
    let a = psurf::scene_file::load("builtin:fog-furnished").unwrap().scene;
    let b = psurf::scene_file::load("builtin:fog-furnished").unwrap().scene;
    let h = psurf::render::scene_hash(&a);
    assert_eq!(h, psurf::render::scene_hash(&b));
    let mut moved = b.clone();
    let k = moved.surfaces.len() / 2;
    if let Shape::Triangle { ref mut p } = moved.surfaces[k].shape {
        p[1].x = f32::from_bits(p[1].x.to_bits() + 1);
    } else {
        panic!("triangle expected");
    }
    assert_ne!(h, psurf::render::scene_hash(&moved));
    let mut recoloured = b;
    recoloured.surfaces[0].material = psurf_core::scene::Material::Diffuse(Vec3::splat(0.5));
    assert_ne!(h, psurf::render::scene_hash(&recoloured));
}
