//! End-to-end tests of the `psurf` binary.

use std::path::Path;
use std::process::{Command, Output};

fn psurf(args: &[&str], dir: &Path) -> Output {
    // Measured `auto` picks are cached in the test's own folder, never the user's.
    Command::new(env!("CARGO_BIN_EXE_psurf"))
        .args(args)
        .current_dir(dir)
        .env("PSURF_CACHE_DIR", dir.join("cache"))
        .output()
        .expect("run psurf")
}

/// A scratch folder `psurf-cli-TAG-…`, removed with its files when the
/// value is dropped; it reads as the folder's path.
struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

fn temp_dir(tag: &str) -> Scratch {
    let d = tempfile::Builder::new().prefix(&format!("psurf-cli-{tag}-")).tempdir();
    Scratch(d.expect("create a scratch folder"))
}

/// The names in `dir`, sorted.
fn file_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

const TINY: &str = r#"{
  "camera": {"position": [0, 1, 3], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov_deg": 50, "resolution": [20, 12]},
  "medium": {"sigma_s": [0.3, 0.4, 0.5], "sigma_a": 0.05, "phase": {"type": "hg", "g": 0.4}},
  "lights": [{"type": "sphere", "center": [0, 1.5, 0], "radius": 0.2, "radiance": 5}],
  "surfaces": [{"type": "quad", "corner": [-2, 0, -2], "edge_u": [0, 0, 4], "edge_v": [4, 0, 0]}]
}"#;

#[test]
fn render_writes_exr_and_png_and_reports() {
    let dir = temp_dir("render");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let out = psurf(
        &[
            "render",
            "tiny.json",
            "--estimator",
            "pt",
            "--spp",
            "4",
            "--passes",
            "1",
            "--out",
            "a.exr",
            "--png",
            "a.png",
        ],
        &dir,
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for key in [
        "scene:",
        "estimator:  pt",
        "paths:      all",
        "resolution: 20x12",
        "4 spp",
        "time:",
        "rays/s",
    ] {
        assert!(stdout.contains(key), "report lacks {key:?}:\n{stdout}");
    }
    let img = psurf::output::read_exr(&dir.join("a.exr")).unwrap();
    assert_eq!((img.width, img.height), (20, 12));
    assert!(img.pixels.iter().flatten().all(|v| v.is_finite() && *v >= 0.0));
    assert!(img.mean() > 0.0);
    let png = std::fs::read(dir.join("a.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // Nothing but the scene and the two outputs is left behind (no temporary files).
    assert_eq!(file_names(&dir), ["a.exr", "a.png", "tiny.json"]);
}

/// The README's first command: `psurf render` with no flags renders the
/// fog room with `auto` under a budget of 10 s.
#[test]
fn render_defaults_to_auto_on_fog_room_for_ten_seconds() {
    let dir = temp_dir("default");
    let t0 = std::time::Instant::now();
    let out = psurf(&["render", "--no-png"], &dir);
    let wall = t0.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    for key in [
        "builtin:fog-room",
        "256x256",
        "(picked by --estimator auto)",
        "auto:       picked by rules",
        "s of 10.000 s spent",
    ] {
        assert!(
            stdout.contains(key),
            "the default render's report lacks {key:?}:\n{stdout}"
        );
    }
    assert!(wall < 20.0, "a 10 s default took {wall:.1} s");
    assert!(dir.join("psurf.exr").exists());
}

#[test]
fn time_budget_runs_passes() {
    let dir = temp_dir("time");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let out = psurf(&["render", "tiny.json", "--time", "0.3", "--no-png"], &dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("passes"), "{stdout}");
}

#[test]
fn bad_scene_exits_2_with_the_field_named() {
    let dir = temp_dir("bad");
    std::fs::write(
        dir.join("bad.json"),
        TINY.replace(r#""radius": 0.2"#, r#""radius": -1"#),
    )
    .unwrap();
    let out = psurf(&["render", "bad.json", "--spp", "1"], &dir);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.json") && stderr.contains("`lights[0].radius`"),
        "{stderr}"
    );
    assert!(!dir.join("psurf.exr").exists(), "an image was written for a bad scene");
}

#[test]
fn bad_arguments_exit_2() {
    let dir = temp_dir("args");
    for args in [
        &["render", "--spp", "0"][..],
        &["render", "--spp", "x"],
        &["render", "--time", "-1"],
        &["render", "--estimator", "nope"],
        &["render", "--paths", "some"],
        &["render", "missing.json"],
        &["scenes", "--dump", "nope"],
        &["render", "--estimator", "planes:1,1"],
        &["render", "--estimator", "planes:0,2"],
        &["render", "--estimator", "hyperboloids:1"],
        &["render", "--estimator", "cones+hyperboloids:x"],
        &["render", "--estimator", "beams+spheres"],
        &["render", "--estimator", "beams+planes"],
        &["render", "--estimator", "planes", "--photons", "0"],
        &["render", "--estimator", "beams", "--radius", "0"],
        &["render", "--estimator", "pt", "--only"],
        &["render", "--passes", "0"],
        &["render", "--max-bounces", "500"],
        &["render", "--min-bounces", "0"],
        &["render", "--min-bounces", "3", "--paths", "all"],
        &[
            "render",
            "--paths",
            "medium",
            "--min-bounces",
            "7",
            "--max-bounces",
            "6",
        ],
        &["render", "--estimator", "toroids:2,2"],
        &["render", "--estimator", "toroids:1,8"],
        &["render", "--max-memory", "abc"],
        &["render", "--max-memory", "0"],
        &["render", "--max-memory", "5 parsecs"],
        &["render", "--exposure", "nan"],
        &["render", "--first-pass", "-1"],
        &["estimators", "--max-bounces", "500"],
        &["estimators", "missing.json"],
        &["reference", "--time", "0"],
        &["merge", "out.exr"],
    ] {
        let out = psurf(args, &dir);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stderr.is_empty());
    }
}

/// An output that cannot be written (a missing folder, a folder in the
/// way, a compare folder under a file) fails with exit 1 and the path named
/// before anything is rendered: with a 10-minute budget, the command would
/// otherwise run for that long before the write failed.
#[test]
fn unwritable_outputs_fail_before_rendering() {
    let dir = temp_dir("unwritable");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    std::fs::write(dir.join("a_file"), "").unwrap();
    std::fs::create_dir_all(dir.join("a_folder.exr")).unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["render", "tiny.json", "--time", "600", "--out", "missing/a.exr"],
            "missing/a.exr",
        ),
        (
            &["render", "tiny.json", "--time", "600", "--png", "missing/a.png"],
            "missing/a.png",
        ),
        (
            &["render", "tiny.json", "--time", "600", "--out", "a_folder.exr"],
            "a_folder.exr",
        ),
        (
            &["reference", "tiny.json", "--time", "600", "--out", "missing/r.exr"],
            "missing/r.exr",
        ),
        (
            &["reference", "tiny.json", "--time", "600", "--png", "missing/r.png"],
            "missing/r.png",
        ),
        (
            &[
                "compare",
                "tiny.json",
                "--estimators",
                "pt",
                "--time",
                "600",
                "--out-dir",
                "a_file/cmp",
            ],
            "a_file/cmp",
        ),
    ];
    for (args, named) in cases {
        let start = std::time::Instant::now();
        let out = psurf(args, &dir);
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert_eq!(out.status.code(), Some(1), "{args:?}:\n{stdout}\n{stderr}");
        assert!(
            stderr.contains(named),
            "{args:?}: the error does not name {named}:\n{stderr}"
        );
        // Nothing was rendered: no report, no reference pass, and far less
        // time than the budget.
        assert!(
            !stdout.contains("rays/s") && !stderr.contains("rendering"),
            "{args:?}:\n{stdout}\n{stderr}"
        );
        assert!(start.elapsed().as_secs() < 60, "{args:?} ran for {:?}", start.elapsed());
    }
    // The check leaves no temporary file behind.
    assert_eq!(file_names(&dir), ["a_file", "a_folder.exr", "tiny.json"]);
}

#[test]
fn memory_limit_refuses_up_front_with_the_estimate() {
    let dir = temp_dir("memory");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let start = std::time::Instant::now();
    let out = psurf(
        &[
            "render",
            "tiny.json",
            "--estimator",
            "3-planes",
            "--photons",
            "10000000",
            "--max-memory",
            "64MiB",
            "--out",
            "never.exr",
        ],
        &dir,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--max-memory") && err.contains("needs about") && err.contains("64.0 MiB"),
        "{err}"
    );
    assert!(err.contains("photon paths per pass fit"), "{err}");
    assert!(!dir.join("never.exr").exists());
    // Refused from the pilot, without tracing ten million paths.
    assert!(start.elapsed().as_secs_f64() < 20.0, "{:?}", start.elapsed());
    // The suggested count fits.
    let fit: String = err
        .split("at most about ")
        .nth(1)
        .unwrap()
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    let out = psurf(
        &[
            "render",
            "tiny.json",
            "--estimator",
            "3-planes",
            "--photons",
            &(fit.parse::<u64>().unwrap() / 2).to_string(),
            "--max-memory",
            "64MiB",
            "--spp",
            "1",
            "--passes",
            "1",
            "--no-png",
            "--out",
            "fits.exr",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("memory:     about"), "{stdout}");
}

#[test]
fn scenes_lists_and_dumps_builtins() {
    let dir = temp_dir("scenes");
    let out = psurf(&["scenes"], &dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    for name in ["builtin:fog-room", "builtin:fog-point", "builtin:fog-spot"] {
        assert!(stdout.contains(name), "{stdout}");
    }
    for name in ["fog-room", "fog-point", "builtin:fog-spot"] {
        let out = psurf(&["scenes", "--dump", name], &dir);
        assert!(out.status.success());
        let text = String::from_utf8(out.stdout).unwrap();
        // The dump is a loadable scene identical to the built-in.
        let a = psurf::scene_file::load_str("dump.json", &text, &dir).unwrap();
        let b = psurf::scene_file::load(&format!("builtin:{}", name.trim_start_matches("builtin:"))).unwrap();
        assert_eq!(a.scene.camera, b.scene.camera);
        assert_eq!(a.scene.surfaces, b.scene.surfaces);
        assert_eq!(a.scene.lights.len(), b.scene.lights.len());
    }
}

#[test]
fn photon_estimators_render_and_report_the_split() {
    let dir = temp_dir("photons");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    for (est, extra) in [
        ("planes", &["--only"][..]),
        ("3-planes", &["--combine", "avg"]),
        ("planes:1,3+planes:2,3", &[]),
        ("beams", &["--radius", "0.05"]),
        ("points", &["--radius", "0.1"]),
    ] {
        let mut args = vec![
            "render",
            "tiny.json",
            "--estimator",
            est,
            "--paths",
            "medium",
            "--photons",
            "300",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--passes", "2", "--spp", "1", "--out", "e.exr", "--no-png"]);
        let out = psurf(&args, &dir);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{est}: {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.contains("split:") && stdout.contains("2 passes"),
            "{est}: {stdout}"
        );
        let img = psurf::output::read_exr(&dir.join("e.exr")).unwrap();
        assert!(
            img.pixels.iter().flatten().all(|v| v.is_finite()),
            "{est}: non-finite pixels"
        );
        assert!(img.mean() > 0.0, "{est}: black image");
    }
}

/// The image mean and its standard error from a `--report` CSV's last line.
fn report_mean(dir: &Path, csv: &str) -> (f64, f64) {
    let text = std::fs::read_to_string(dir.join(csv)).unwrap();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .skip(5)
        .take(2)
        .map(|v| v.parse().unwrap())
        .collect();
    (last[0], last[1])
}

#[test]
fn min_bounces_splits_the_medium_paths_by_length() {
    // Paths of 1-2 and of 3-5 scattering vertices add up to those of 1-5,
    // for the path tracer and for a photon estimator that computes lengths
    // 3-5 only (--only), within 4 standard errors.
    let dir = temp_dir("min-bounces");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let run = |extra: &[&str], csv: &str| {
        let mut args = vec![
            "render",
            "tiny.json",
            "--paths",
            "medium",
            "--passes",
            "24",
            "--seed",
            "3",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--report", csv, "--out", "m.exr", "--no-png"]);
        let out = psurf(&args, &dir);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        report_mean(&dir, csv)
    };
    let all = run(&["--estimator", "pt", "--max-bounces", "5", "--spp", "8"], "all.csv");
    let low = run(&["--estimator", "pt", "--max-bounces", "2", "--spp", "8"], "low.csv");
    let high = run(
        &[
            "--estimator",
            "pt",
            "--min-bounces",
            "3",
            "--max-bounces",
            "5",
            "--spp",
            "8",
        ],
        "high.csv",
    );
    let photons = run(
        &[
            "--min-bounces",
            "3",
            "--max-bounces",
            "5",
            "--estimator",
            "planes",
            "--only",
            "--photons",
            "400",
            "--spp",
            "2",
        ],
        "photons.csv",
    );
    for (what, (m, se)) in [("pt", high), ("planes --only", photons)] {
        let (sum, sum_se) = (low.0 + m, (low.1 * low.1 + se * se).sqrt());
        let z = (sum - all.0) / (sum_se * sum_se + all.1 * all.1).sqrt();
        assert!(
            z.abs() < 4.0,
            "{what}: lengths 1-2 ({low:?}) + 3-5 ({m}, {se}) = {sum} vs 1-5 {all:?}: z = {z}"
        );
    }
    assert!(high.0 > 10.0 * high.1, "lengths 3-5 carry no signal: {high:?}");
}

#[test]
fn report_columns_match_errors_computed_from_the_images() {
    let dir = temp_dir("report");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let out = psurf(
        &[
            "render",
            "tiny.json",
            "--estimator",
            "pt",
            "--spp",
            "32",
            "--passes",
            "1",
            "--out",
            "ref.exr",
            "--no-png",
        ],
        &dir,
    );
    assert!(out.status.success());
    let args = [
        "render",
        "tiny.json",
        "--estimator",
        "planes",
        "--paths",
        "medium",
        "--photons",
        "300",
        "--spp",
        "1",
        "--passes",
        "3",
        "--seed",
        "8",
        "--reference",
        "ref.exr",
        "--report",
        "r.csv",
        "--out",
        "x.exr",
        "--no-png",
    ];
    let out = psurf(&args, &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("r.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "pass,elapsed_s,photon_paths,camera_samples,spp,mean,mean_se,rel_mse,mse,bias,bias_se,own_rel_mse,\
         spp_pt,pass_photons,pass_spp,pass_spp_pt"
    );
    assert_eq!(lines.len(), 4, "{csv}");
    let last: Vec<&str> = lines[3].split(',').collect();
    let num = |i: usize| {
        last[i]
            .parse::<f64>()
            .unwrap_or_else(|_| panic!("column {i} of {:?}", lines[3]))
    };
    assert_eq!((num(0), num(2), num(3), num(4)), (3.0, 900.0, 3.0 * 20.0 * 12.0, 3.0));
    // The pass sizes: the complement takes --spp when --spp-pt is not given.
    assert_eq!((num(12), num(13), num(14), num(15)), (3.0, 300.0, 1.0, 1.0));
    // Independent computation from the written images.
    let x = psurf::output::read_exr(&dir.join("x.exr")).unwrap();
    let r = psurf::output::read_exr(&dir.join("ref.exr")).unwrap();
    let (mut rel, mut mse, mut mx, mut mr) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (a, b) in x.pixels.iter().zip(&r.pixels) {
        for c in 0..3 {
            let (a, b) = (a[c] as f64, b[c] as f64);
            rel += (a - b).powi(2) / (b * b + 0.01);
            mse += (a - b).powi(2);
            mx += a;
            mr += b;
        }
    }
    let n = (3 * x.pixels.len()) as f64;
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= 1e-5 * want.abs().max(1e-9),
            "{what}: report {got}, images {want}"
        );
    };
    close(num(5), mx / n, "mean");
    close(num(7), rel / n, "rel_mse");
    close(num(8), mse / n, "mse");
    close(num(9), (mx - mr) / n, "bias");
    assert!(num(6) > 0.0 && num(10) == num(6));
    // Without a reference the error columns stay empty.
    let out = psurf(
        &[
            "render",
            "tiny.json",
            "--spp",
            "1",
            "--passes",
            "2",
            "--report",
            "s.csv",
            "--out",
            "y.exr",
            "--no-png",
        ],
        &dir,
    );
    assert!(out.status.success());
    let csv = std::fs::read_to_string(dir.join("s.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert!(
        !row[6].is_empty() && row[7].is_empty() && row[8].is_empty() && row[9].is_empty(),
        "{csv}"
    );
    // Bad references: not an EXR, missing, wrong size, NaN pixels.
    std::fs::write(dir.join("bad.exr"), "not an image").unwrap();
    let mut nan = r.clone();
    nan.pixels[3][1] = f32::NAN;
    psurf::output::write_exr(&dir.join("nan.exr"), &nan, None).unwrap();
    for (refname, scene) in [
        ("bad.exr", "tiny.json"),
        ("missing.exr", "tiny.json"),
        ("ref.exr", "builtin:fog-point"),
        ("nan.exr", "tiny.json"),
    ] {
        let out = psurf(
            &[
                "render",
                scene,
                "--spp",
                "1",
                "--reference",
                refname,
                "--no-png",
                "--out",
                "z.exr",
            ],
            &dir,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{refname} with {scene}: {err}");
        assert!(err.contains("--reference"), "{err}");
    }
}

/// Runs `psurf render tiny.json --time 60 --report r.csv --out OUT
/// --no-png` in `dir`, waits until the report has `lines` lines (header and
/// passes), calls `before`, sends a real SIGINT and waits for the exit;
/// asserts that it stopped within 30 s of the start.
fn interrupted_render(dir: &Path, out: &str, lines: usize, before: impl FnOnce()) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_psurf"))
        .args([
            "render",
            "tiny.json",
            "--time",
            "60",
            "--report",
            "r.csv",
            "--out",
            out,
            "--no-png",
        ])
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while std::fs::read_to_string(dir.join("r.csv")).map_or(0, |s| s.lines().count()) < lines {
        assert!(start.elapsed().as_secs() < 30, "no passes reported");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    before();
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let output = child.wait_with_output().unwrap();
    assert!(start.elapsed().as_secs() < 30, "the render did not stop on SIGINT");
    output
}

#[test]
fn sigint_keeps_the_image_and_the_report() {
    let dir = temp_dir("sigint");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    // Wait until a few passes are reported, then send a real SIGINT.
    let out = interrupted_render(&dir, "i.exr", 4, || {});
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    let img = psurf::output::read_exr(&dir.join("i.exr")).unwrap();
    assert_eq!((img.width, img.height), (20, 12));
    assert!(img.mean() > 0.0 && img.pixels.iter().flatten().all(|v| v.is_finite()));
    let csv = std::fs::read_to_string(dir.join("r.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    let passes: u64 = last.split(',').next().unwrap().parse().unwrap();
    assert_eq!(
        csv.lines().count() as u64,
        passes + 1,
        "one line per pass plus the header"
    );
}

/// A render whose output folder is gone when it ends (removed after the
/// start-up check, here mid-render) writes its image to the system's
/// temporary folder instead, says where, and exits 1.
#[test]
fn a_failed_final_write_keeps_the_image_elsewhere() {
    let dir = temp_dir("fallback");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let out = interrupted_render(&dir, "sub/i.exr", 3, || {
        std::fs::remove_dir_all(dir.join("sub")).unwrap()
    });
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("sub/i.exr"), "{stderr}");
    let fallback = stderr
        .split("the image was written to ")
        .nth(1)
        .and_then(|rest| rest.split(" instead").next())
        .unwrap_or_else(|| panic!("no fallback path in {stderr}"));
    let img = psurf::output::read_exr(Path::new(fallback)).unwrap();
    let _ = std::fs::remove_file(fallback);
    assert_eq!((img.width, img.height), (20, 12));
    assert!(img.mean() > 0.0 && img.pixels.iter().flatten().all(|v| v.is_finite()));
}

/// The last line of a report, split into columns.
fn last_report_row(dir: &Path, csv: &str) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(csv)).unwrap();
    text.lines().last().unwrap().split(',').map(str::to_owned).collect()
}

#[test]
fn merge_of_pieces_equals_one_long_render() {
    let dir = temp_dir("merge");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let common = [
        "render",
        "tiny.json",
        "--estimator",
        "planes",
        "--paths",
        "medium",
        "--photons",
        "200",
        "--spp",
        "2",
        "--seed",
        "5",
        "--no-png",
    ];
    let run = |extra: &[&str]| {
        let out = psurf(&[&common[..], extra].concat(), &dir);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&["--passes", "4", "--out", "full.exr", "--report", "full.csv"]);
    for k in 0..4 {
        let (first, out) = (k.to_string(), format!("p{k}.exr"));
        run(&["--passes", "1", "--first-pass", &first, "--out", &out]);
    }
    let out = psurf(&["merge", "m.exr", "p2.exr", "p0.exr", "p3.exr", "p1.exr"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (full, full_rec) = psurf::output::read_exr_with_record(&dir.join("full.exr")).unwrap();
    let (merged, rec) = psurf::output::read_exr_with_record(&dir.join("m.exr")).unwrap();
    let (full_rec, rec) = (full_rec.unwrap(), rec.unwrap());
    assert_eq!(rec, full_rec, "merged record");
    assert!(full.mean() > 0.0);
    for (k, (a, b)) in full.pixels.iter().zip(&merged.pixels).enumerate() {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-6 * a[c].abs() + 1e-9,
                "pixel {k} channel {c}: one render {}, merged {}",
                a[c],
                b[c]
            );
        }
    }
    // The 4-pass render's own error estimate, recomputed from the pieces.
    let pieces: Vec<_> = (0..4)
        .map(|k| psurf::output::read_exr(&dir.join(format!("p{k}.exr"))).unwrap())
        .collect();
    let mut own = 0.0;
    for i in 0..full.pixels.len() {
        for c in 0..3 {
            let xs: Vec<f64> = pieces.iter().map(|p| p.pixels[i][c] as f64).collect();
            let m = xs.iter().sum::<f64>() / 4.0;
            let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 3.0;
            own += var / 4.0 / (m * m + 0.01);
        }
    }
    own /= (3 * full.pixels.len()) as f64;
    let reported: f64 = last_report_row(&dir, "full.csv")[11].parse().unwrap();
    assert!(
        (reported - own).abs() <= 1e-4 * own,
        "own_rel_mse {reported} vs {own} from the pieces"
    );
    // Refusals: other settings, overlapping passes, foreign or broken files.
    run(&[
        "--passes",
        "1",
        "--first-pass",
        "4",
        "--max-bounces",
        "5",
        "--out",
        "other.exr",
    ]);
    psurf::output::write_exr(&dir.join("foreign.exr"), &full, None).unwrap();
    std::fs::write(dir.join("junk.exr"), "not an image").unwrap();
    for (inputs, says) in [
        (&["p0.exr", "other.exr"][..], "other settings"),
        (&["p0.exr", "p1.exr", "p0.exr"], "overlap"),
        (&["m.exr", "p3.exr"], "overlap"),
        (&["p0.exr", "foreign.exr"], "not written by psurf"),
        (&["p0.exr", "junk.exr"], "junk.exr"),
        (&["p0.exr", "missing.exr"], "missing.exr"),
    ] {
        let out = psurf(&[&["merge", "bad.exr"][..], inputs].concat(), &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{inputs:?}: {err}");
        assert!(err.contains(says), "{inputs:?}: {err}");
        assert!(!dir.join("bad.exr").exists(), "{inputs:?} wrote an output");
    }
}

/// Reads a PNG's size.
fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let info = decoder.read_info().unwrap();
    (info.info().width, info.info().height)
}

#[test]
fn compare_writes_the_table_the_curves_the_plot_and_the_strip() {
    let dir = temp_dir("compare");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let base = [
        "compare",
        "tiny.json",
        "--estimators",
        "pt,planes,beams",
        "--paths",
        "medium",
        "--photons",
        "100",
        "--reference-time",
        "0.5",
    ];
    for (extra, passes) in [
        (&["--time", "0.3", "--out-dir", "t"][..], None),
        (&["--equal", "photons", "--passes", "3", "--out-dir", "p"], Some(3)),
    ] {
        let out = psurf(&[&base[..], extra].concat(), &dir);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let sub = dir.join(extra[extra.len() - 1]);
        // One line per estimator in the plot's data, in order.
        let curves = std::fs::read_to_string(sub.join("curves.csv")).unwrap();
        assert_eq!(curves.lines().next(), Some(psurf::compare::CURVES_HEADER));
        let mut labels: Vec<&str> = Vec::new();
        for line in curves.lines().skip(1) {
            let cols: Vec<&str> = line.split(',').collect();
            if labels.last() != Some(&cols[0]) {
                labels.push(cols[0]);
            }
            let rel: f64 = cols[3].parse().unwrap();
            assert!(rel.is_finite() && rel > 0.0, "{line}");
        }
        assert_eq!(labels, ["pt", "planes", "beams"], "{curves}");
        let table = std::fs::read_to_string(sub.join("table.csv")).unwrap();
        let rows: Vec<Vec<&str>> = table.lines().skip(1).map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 3, "{table}");
        for row in &rows {
            // The table's final error is the curve's last point.
            let last = curves
                .lines()
                .rfind(|l| l.starts_with(&format!("{},", row[0])))
                .unwrap();
            assert_eq!(last.split(',').nth(3), Some(row[1]), "{row:?} vs {last}");
            if let Some(n) = passes {
                assert_eq!(row[6], n.to_string(), "{row:?}");
            }
        }
        assert!(stdout.contains("| planes |"), "{stdout}");
        assert_eq!(png_size(&sub.join("relmse.png")), (800, 560));
        // Strip: 4 columns (reference + 3) of 20x12 images enlarged 8x.
        let (w, h) = png_size(&sub.join("strip.png"));
        assert_eq!((w, h), (4 * 160 + 5 * 4, 2 * (96 + 26) + 4));
        for f in ["pt.exr", "planes.exr", "beams.exr", "reference.exr", "table.md"] {
            assert!(sub.join(f).exists(), "{f}");
        }
    }
    for bad in [
        &["compare", "tiny.json", "--estimators", "pt,nope", "--time", "0.1"][..],
        &["compare", "tiny.json", "--estimators", ",", "--time", "0.1"],
        &["compare", "tiny.json", "--time", "0"],
        &["compare", "tiny.json", "--equal", "photons", "--passes", "0"],
        &["compare", "tiny.json", "--reference", "missing.exr"],
    ] {
        let out = psurf(bad, &dir);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{bad:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn auto_picks_the_documented_set() {
    let dir = temp_dir("auto");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let no_medium = TINY.replace(
        r#""medium": {"sigma_s": [0.3, 0.4, 0.5], "sigma_a": 0.05, "phase": {"type": "hg", "g": 0.4}},"#,
        "",
    );
    assert_ne!(no_medium, TINY);
    std::fs::write(dir.join("clear.json"), &no_medium).unwrap();
    // A mesh light: the photon vertices record the emitting triangle, so the
    // light-vertex estimators apply to it as to any area light.
    std::fs::write(
        dir.join("lamp.obj"),
        "v -0.2 1.5 -0.2\nv 0.2 1.5 -0.2\nv 0 1.5 0.2\nf 1 3 2\n",
    )
    .unwrap();
    let mesh = TINY.replace(
        r#"{"type": "sphere", "center": [0, 1.5, 0], "radius": 0.2, "radiance": 5}"#,
        r#"{"type": "mesh", "file": "lamp.obj", "radiance": 5}"#,
    );
    assert_ne!(mesh, TINY);
    std::fs::write(dir.join("mesh.json"), &mesh).unwrap();
    // (scene, extra arguments, the set auto picks) as documented in docs/cli.md.
    let cases: [(&str, &[&str], &str); 10] = [
        (
            "builtin:fog-room",
            &[],
            "light-spheres+light-cones+3-planes+spheres+surface-spheres+surface-cones",
        ),
        ("builtin:fog-room", &["--paths", "single"], "light-spheres+light-cones"),
        (
            "builtin:fog-point",
            &[],
            "light-spheres+light-cones+3-planes+spheres+surface-spheres+surface-cones",
        ),
        ("builtin:fog-point", &["--paths", "single"], "light-spheres+light-cones"),
        (
            "builtin:fog-spot",
            &[],
            "light-spheres+light-cones+3-planes+spheres+surface-spheres+surface-cones",
        ),
        (
            "tiny.json",
            &["--paths", "medium"],
            "light-spheres+light-cones+3-planes+spheres",
        ),
        (
            "tiny.json",
            &["--max-bounces", "2"],
            "light-spheres+light-cones+planes:1,2+spheres+surface-spheres+surface-cones",
        ),
        ("tiny.json", &["--paths", "single"], "light-spheres+light-cones"),
        ("mesh.json", &["--paths", "single"], "light-spheres+light-cones"),
        ("clear.json", &[], "pt"),
    ];
    for (scene, extra, want) in cases {
        let out = psurf(&[&["estimators", scene][..], extra].concat(), &dir);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{scene} {extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let auto = stdout.lines().find_map(|l| l.strip_prefix("auto = ")).unwrap();
        assert!(
            auto.starts_with(&format!("{want} ")),
            "{scene} {extra:?}: auto = {auto}"
        );
        // Every catalogue entry is listed with a verdict.
        for (name, _) in psurf::select::catalogue() {
            assert!(
                stdout
                    .lines()
                    .any(|l| l.starts_with(&format!("{name} ")) && (l.contains(" yes ") || l.contains(" no "))),
                "{scene}: {name} missing:\n{stdout}"
            );
        }
        if want == "pt" {
            assert!(
                stdout.lines().any(|l| l.starts_with("planes ") && l.contains(" no ")),
                "{stdout}"
            );
        }
        // The light-vertex estimators apply exactly where auto picks them (a
        // light wholly in the medium, single scattering
        // in the class).
        for name in ["light-spheres ", "light-cones "] {
            let line = stdout
                .lines()
                .find(|l| l.starts_with(name))
                .unwrap_or_else(|| panic!("{name}:\n{stdout}"));
            assert_eq!(
                line.contains(" yes "),
                want.starts_with("light-spheres"),
                "{scene} {extra:?}: {line}"
            );
        }
        // render --estimator auto renders that set (no photon pass for pt).
        if scene.starts_with("builtin:") {
            continue;
        }
        let args = [
            &[
                "render",
                scene,
                "--estimator",
                "auto",
                "--photons",
                "100",
                "--spp",
                "1",
                "--passes",
                "1",
                "--no-png",
            ][..],
            extra,
        ]
        .concat();
        let out = psurf(&args, &dir);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let est = stdout.lines().find_map(|l| l.strip_prefix("estimator:  ")).unwrap();
        assert!(est.ends_with("(picked by --estimator auto)"), "{est}");
        match want {
            "pt" => {
                assert!(est.starts_with("pt "), "{est}");
                assert!(!stdout.contains("paths traced"), "{stdout}");
            }
            _ => {
                let members = want.replace("3-planes", "planes:1,2+planes:1,3+planes:2,3");
                assert!(est.starts_with(&format!("{members} ")), "{want}: {est}");
            }
        }
    }
}

/// `--time` is a budget from the command's start to the image written, for
/// sets whose default passes take minutes on the 256x256 fog room: the
/// render ends within twice the budget (a margin for a loaded machine; the
/// benchmark holds it to 5%) and says what it spent.
#[test]
fn time_budget_holds_for_slow_sets() {
    let dir = temp_dir("budget");
    for est in ["3-planes+cones+cylinders", "hyperboloids"] {
        let t0 = std::time::Instant::now();
        let out = psurf(
            &[
                "render",
                "builtin:fog-room",
                "--estimator",
                est,
                "--paths",
                "medium",
                "--time",
                "2",
                "--out",
                "b.exr",
                "--no-png",
            ],
            &dir,
        );
        let wall = t0.elapsed().as_secs_f64();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{est}: {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(wall < 4.0, "{est}: a 2 s budget took {wall:.2} s\n{stdout}");
        for key in ["budget:     sizes from", "pass:       ", "s of 2.000 s spent"] {
            assert!(stdout.contains(key), "{est}: report lacks {key:?}:\n{stdout}");
        }
        let (img, rec) = psurf::output::read_exr_with_record(&dir.join("b.exr")).unwrap();
        assert!(img.pixels.iter().flatten().all(|v| v.is_finite()));
        let rec = rec.expect("psurf record");
        assert!(rec.spp_pt > 0 && rec.split.contains("photon paths"), "{rec:?}");
    }
}

/// A budget shorter than the set-up renders one pass and says so.
#[test]
fn a_budget_shorter_than_the_set_up_renders_one_pass_and_says_so() {
    let dir = temp_dir("budget-short");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let out = psurf(
        &[
            "render",
            "tiny.json",
            "--estimator",
            "planes",
            "--paths",
            "medium",
            "--time",
            "1e-6",
            "--out",
            "s.exr",
            "--no-png",
        ],
        &dir,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("the budget was spent before the first pass"),
        "{stderr}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("1 pass "));
    assert!(dir.join("s.exr").exists());
}

/// `psurf estimators --measure`: where one kind of candidate must win, it
/// is the pick: single scattering from a large quad light facing the view
/// in thin fog (a photon estimator: `ut-planes` measure 17x the path
/// tracer's efficiency there, the light spheres and cones 9x), and a scene
/// without a medium (the path tracer, the only candidate). (From a point
/// light the path tracer's equiangular sampling measures better than the
/// photon estimators, so that case no longer has a sure winner.)
#[test]
fn measured_pick_where_one_candidate_must_win() {
    let dir = temp_dir("measure");
    let thin = r#"{
  "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_deg": 40, "resolution": [32, 32]},
  "medium": {"sigma_s": 0.2, "sigma_a": 0.02, "phase": {"type": "isotropic"}},
  "lights": [{"type": "quad", "corner": [-1.5, -1.5, -1], "edge_u": [3, 0, 0], "edge_v": [0, 3, 0], "radiance": 2}]
}"#;
    let clear = r#"{
  "camera": {"position": [0, 1, 3], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov_deg": 50, "resolution": [20, 12]},
  "lights": [{"type": "sphere", "center": [0, 1.5, 0], "radius": 0.2, "radiance": 5}],
  "surfaces": [{"type": "quad", "corner": [-2, 0, -2], "edge_u": [0, 0, 4], "edge_v": [4, 0, 0]}]
}"#;
    std::fs::write(dir.join("thin.json"), thin).unwrap();
    std::fs::write(dir.join("clear.json"), clear).unwrap();
    let photon_sets = [
        "ut-planes",
        "light-spheres+light-cones",
        "ut-planes+vt-planes+uv-planes",
    ];
    for (scene, paths, wants) in [
        ("thin.json", "single", &photon_sets[..]),
        ("clear.json", "all", &["pt"][..]),
    ] {
        let run = |args: &[&str]| {
            let out = Command::new(env!("CARGO_BIN_EXE_psurf"))
                .args(args)
                .current_dir(&dir)
                .env("PSURF_CACHE_DIR", dir.join("cache"))
                .output()
                .expect("run psurf");
            let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
            assert!(
                out.status.success(),
                "{stdout}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            stdout
        };
        let stdout = run(&[
            "estimators",
            scene,
            "--paths",
            paths,
            "--measure",
            "--time",
            "1",
            "--seed",
            "3",
        ]);
        let want = stdout
            .lines()
            .find_map(|l| l.strip_prefix("measured pick = "))
            .unwrap_or_else(|| panic!("{scene}: no measured pick:\n{stdout}"))
            .to_owned();
        // (The pick may carry member fractions from the second round.)
        let members = |spec: &str| {
            spec.split('+')
                .map(|m| m.split('@').next().unwrap_or(m).to_owned())
                .collect::<Vec<_>>()
        };
        assert!(
            wants.iter().any(|w| members(w) == members(&want)),
            "{scene} (seed 3): expected a pick among {wants:?}, found {want}:\n{stdout}"
        );
        // A short `auto` render takes the cached pick.
        let stdout = run(&[
            "render",
            scene,
            "--paths",
            paths,
            "--estimator",
            "auto",
            "--time",
            "1",
            "--no-png",
        ]);
        assert!(
            stdout.contains(&format!("auto:       {want}, measured earlier")),
            "{scene}: the cached pick was not used:\n{stdout}"
        );
    }
    assert!(dir.join("cache").join("auto-picks.tsv").exists());
}

/// `psurf estimators --measure --candidate`: a candidate that does not
/// parse, or computes nothing of the class (it would measure no variance
/// and be picked), is refused before anything runs, naming the flag; and
/// `--candidate` needs `--measure`.
#[test]
fn measure_refuses_candidates_that_compute_nothing() {
    let dir = temp_dir("candidates");
    for (args, want) in [
        (
            &["--paths", "single", "--measure", "--candidate", "ut-planes"][..],
            "--candidate ut-planes: needs a quad light wholly inside the medium",
        ),
        (
            &["--measure", "--candidate", "nonsense"][..],
            "--candidate nonsense: unknown estimator",
        ),
        (&["--candidate", "pt"][..], "--candidate: only with --measure"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_psurf"))
            .args(["estimators", "builtin:fog-spot", "--time", "1"])
            .args(args)
            .env("PSURF_CACHE_DIR", dir.join("cache"))
            .output()
            .expect("run psurf");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}: printed before refusing");
    }
    assert!(!dir.join("cache").exists(), "a refused measurement cached a pick");
}

/// Pieces with passes of different sizes merge, weighted by their photon
/// paths: the unbiased combination that one run over their photons gives.
#[test]
fn merge_weights_pieces_of_different_sizes_by_their_samples() {
    let dir = temp_dir("merge-sizes");
    std::fs::write(dir.join("tiny.json"), TINY).unwrap();
    let piece = |photons: &str, passes: &str, first: &str, out: &str| {
        let o = psurf(
            &[
                "render",
                "tiny.json",
                "--estimator",
                "planes",
                "--paths",
                "medium",
                "--photons",
                photons,
                "--spp",
                "2",
                "--spp-pt",
                "3",
                "--passes",
                passes,
                "--first-pass",
                first,
                "--out",
                out,
                "--no-png",
            ],
            &dir,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    piece("100", "2", "0", "a.exr");
    piece("300", "1", "2", "b.exr");
    let o = psurf(&["merge", "m.exr", "a.exr", "b.exr"], &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |f: &str| psurf::output::read_exr_with_record(&dir.join(f)).unwrap();
    let ((a, ra), (b, rb), (m, rm)) = (read("a.exr"), read("b.exr"), read("m.exr"));
    let (ra, rb, rm) = (ra.unwrap(), rb.unwrap(), rm.unwrap());
    assert_eq!((ra.photon_paths, rb.photon_paths, rm.photon_paths), (200, 300, 500));
    assert_eq!((ra.spp_pt, rb.spp_pt, rm.spp_pt), (6, 3, 9));
    for ((x, y), z) in a.pixels.iter().zip(&b.pixels).zip(&m.pixels) {
        for c in 0..3 {
            let want = (200.0 * x[c] as f64 + 300.0 * y[c] as f64) / 500.0;
            assert!(
                (z[c] as f64 - want).abs() <= 1e-6 * want.abs().max(1e-6),
                "{} vs {want}",
                z[c]
            );
        }
    }
}

/// `render --help` lists every name and pattern psurf-core parses, each of
/// which parses (the help is generated from the registry, so it cannot
/// drift from the parser).
#[test]
fn render_help_lists_every_estimator_name() {
    use psurf_core::estimator::{Combine, EstimatorSet, NAMES, PATTERNS};
    let dir = temp_dir("help-names");
    let out = psurf(&["render", "--help"], &dir);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for name in NAMES.iter().map(|n| n.name).chain(PATTERNS.iter().map(|p| p.usage)) {
        assert!(
            help.lines().any(|l| l.trim_start().starts_with(&format!("{name} "))),
            "{name} missing from render --help:\n{help}"
        );
    }
    for n in NAMES {
        let set = EstimatorSet::parse(n.name, Combine::Mis, 0.1).unwrap();
        assert_eq!(set.members, n.members, "{}", n.name);
    }
    for (p, example) in PATTERNS.iter().zip(["planes:1,3", "hyperboloids:3", "toroids:1,3"]) {
        assert!(example.starts_with(p.prefix));
        assert!(EstimatorSet::parse(example, Combine::Mis, 0.1).is_ok(), "{example}");
    }
}
