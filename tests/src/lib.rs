//! Shared helpers of psurf's integration tests, and an example host engine ([`embed`]).

pub mod embed;
pub mod unbiased;

use psurf::render::{Image, Method, Passes, RenderSettings, render};
use psurf::scene_file::{LoadedScene, load_str};
use psurf_core::pt::PtConfig;
use std::path::Path;

/// Loads a scene from JSON text, panicking with the loader's message.
pub fn scene(json: &str) -> LoadedScene {
    load_str("test-scene.json", json, Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

/// Per-pixel, per-channel mean and standard error over independent passes.
pub struct PassStats {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Mean per pixel and channel.
    pub mean: Vec<[f64; 3]>,
    /// Standard error of the mean per pixel and channel.
    pub se: Vec<[f64; 3]>,
    /// Mean over the whole image of each pass (for the image-mean test).
    pub image_means: Vec<f64>,
    /// The passes' images.
    pub images: Vec<Image>,
}

impl PassStats {
    /// Mean of the image mean over passes and its standard error.
    pub fn image_mean(&self) -> (f64, f64) {
        mean_se(&self.image_means)
    }

    /// Mean and standard error of the mean over pixels `[x0, x1) × [y0, y1)`
    /// and channels, from the passes' region means: valid even when pixels
    /// of one pass are correlated (photon estimators share their photons).
    pub fn region(&self, x0: u32, y0: u32, x1: u32, y1: u32) -> (f64, f64) {
        let w = self.width as usize;
        let per_pass: Vec<f64> = self
            .images
            .iter()
            .map(|im| {
                let mut acc = 0.0;
                for y in y0 as usize..y1 as usize {
                    for x in x0 as usize..x1 as usize {
                        acc += im.pixels[y * w + x].iter().map(|&v| v as f64).sum::<f64>();
                    }
                }
                acc / (3 * (x1 - x0) * (y1 - y0)) as f64
            })
            .collect();
        mean_se(&per_pass)
    }

    /// The image and its four quadrants (top-left, top-right, bottom-left,
    /// bottom-right) as (mean, standard error).
    pub fn regions(&self) -> Vec<(f64, f64)> {
        let (w, h) = (self.width, self.height);
        let mut out = vec![self.image_mean()];
        for q in 0..4 {
            let (qx, qy) = (q % 2, q / 2);
            out.push(self.region(qx * w / 2, qy * h / 2, (qx + 1) * w / 2, (qy + 1) * h / 2));
        }
        out
    }
}

/// Asserts that two independent renders agree on the image mean and each
/// quadrant within 4 combined standard errors (from per-pass region means);
/// `what` names the comparison (with its seed) in messages. Also asserts
/// that the first is not black.
pub fn assert_regions_agree(a: &PassStats, b: &PassStats, what: &str) {
    let (ra, rb) = (a.regions(), b.regions());
    assert!(ra[0].0 > 0.0, "{what}: black image");
    for (r, (x, y)) in ra.iter().zip(&rb).enumerate() {
        let z = (x.0 - y.0) / (x.1 * x.1 + y.1 * y.1).sqrt();
        eprintln!(
            "{what}: region {r}: {:.6} ± {:.6} vs {:.6} ± {:.6}, z = {z:.2}",
            x.0, x.1, y.0, y.1
        );
        assert!(
            z.abs() < 4.0,
            "{what}: region {r} (0 = image, 1-4 = quadrants): {:.6} ± {:.6} vs {:.6} ± {:.6}, z = {z:.2}",
            x.0,
            x.1,
            y.0,
            y.1
        );
    }
}

/// Sample mean and standard error of the mean.
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Renders `passes` independent passes (seeds `seed0 + k`) of `spp` samples each
/// with the path tracer.
pub fn render_passes(scene: &LoadedScene, pt: PtConfig, spp: u32, passes: u32, seed0: u64) -> PassStats {
    render_passes_with(scene, &RenderSettings::pt(pt, spp, 0), passes, seed0)
}

/// Renders `passes` independent one-pass renders of `settings` with seeds `seed0 + k`.
pub fn render_passes_with(scene: &LoadedScene, settings: &RenderSettings, passes: u32, seed0: u64) -> PassStats {
    let images: Vec<Image> = (0..passes)
        .map(|k| {
            let s = RenderSettings {
                seed: seed0 + k as u64,
                passes: Passes::Count(1),
                ..settings.clone()
            };
            let img = render(scene, &s).expect("render").0;
            if let Some(p) = img.pixels.iter().flatten().find(|v| !v.is_finite()) {
                panic!("seed {}: non-finite pixel value {p}", s.seed);
            }
            img
        })
        .collect();
    stats_of(&images)
}

/// Per-pixel statistics of independent images.
pub fn stats_of(images: &[Image]) -> PassStats {
    let (w, h) = (images[0].width, images[0].height);
    let np = (w * h) as usize;
    let mut mean = vec![[0.0; 3]; np];
    let mut se = vec![[0.0; 3]; np];
    for i in 0..np {
        for c in 0..3 {
            let xs: Vec<f64> = images.iter().map(|im| im.pixels[i][c] as f64).collect();
            let (m, s) = mean_se(&xs);
            mean[i][c] = m;
            se[i][c] = s;
        }
    }
    PassStats {
        width: w,
        height: h,
        mean,
        se,
        image_means: images.iter().map(Image::mean).collect(),
        images: images.to_vec(),
    }
}

/// Photon-estimator settings: `estimator` with `photons` paths and `spp`
/// camera samples per pass, only what the estimators compute.
pub fn photon_settings(
    pt: PtConfig,
    estimator: &str,
    combine: psurf_core::estimator::Combine,
    photons: u32,
    spp: u32,
) -> RenderSettings {
    let set = psurf_core::estimator::EstimatorSet::parse(estimator, combine, 0.02).expect("estimator");
    RenderSettings {
        pt,
        method: Method::Photons {
            set,
            photons,
            only: true,
        },
        spp,
        spp_pt: None,
        passes: Passes::Count(1),
        budget: psurf::render::Budget::default(),
        seed: 0,
        first_pass: 0,
        threads: 0,
        simd: true,
        stop: None,
    }
}

/// 1D composite Gauss–Legendre quadrature (8 nodes per panel) of `f` over [a, b].
pub fn gauss_legendre(f: impl Fn(f64) -> f64, a: f64, b: f64, panels: usize) -> f64 {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let h = (b - a) / panels as f64;
    let mut acc = 0.0;
    for p in 0..panels {
        let c = a + (p as f64 + 0.5) * h;
        for k in 0..4 {
            let dx = 0.5 * h * X[k];
            acc += W[k] * (f(c - dx) + f(c + dx));
        }
    }
    acc * 0.5 * h
}

/// An f64 pinhole camera with the scene-format conventions: full vertical
/// field of view, pixel (0, 0) at the top-left. Written independently of
/// `psurf_core::camera` so that it checks that code too.
pub struct PinholeF64 {
    /// Eye.
    pub pos: [f64; 3],
    /// Target.
    pub look_at: [f64; 3],
    /// Up vector.
    pub up: [f64; 3],
    /// Full vertical field of view in degrees.
    pub fov_deg: f64,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl PinholeF64 {
    /// The unit direction of the ray through image position (x, y).
    pub fn dir(&self, x: f64, y: f64) -> [f64; 3] {
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let norm = |a: [f64; 3]| {
            let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            [a[0] / l, a[1] / l, a[2] / l]
        };
        let f = norm(sub(self.look_at, self.pos));
        let r = norm(cross(f, self.up));
        let u = cross(r, f);
        let t = (0.5 * self.fov_deg.to_radians()).tan();
        let (w, h) = (self.width as f64, self.height as f64);
        let sx = (2.0 * x / w - 1.0) * t * w / h;
        let sy = (1.0 - 2.0 * y / h) * t;
        norm([
            f[0] + sx * r[0] + sy * u[0],
            f[1] + sx * r[1] + sy * u[1],
            f[2] + sx * r[2] + sy * u[2],
        ])
    }
}

/// A random (t_1, t_2)-plane primitive with its corner in the cube
/// [-extent, extent]³ and edge lengths in [0.05, 0.05 + max_len), in uniformly
/// random directions: for kernel and BVH tests and benchmarks.
pub fn random_plane(
    rng: &mut psurf_core::rng::Rng,
    extent: f32,
    max_len: f32,
) -> psurf_core::estimator::plane::PlanePrim {
    use psurf_core::Vec3;
    use psurf_core::sampling::uniform_sphere;
    let o = (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0) * extent;
    let (la, lb) = (0.05 + max_len * rng.uniform(), 0.05 + max_len * rng.uniform());
    psurf_core::estimator::plane::PlanePrim {
        o,
        e_a: uniform_sphere(rng.uniform2()) * la,
        e_b: uniform_sphere(rng.uniform2()) * lb,
        a0: 0.0,
        len_a: la,
        len_b: lb,
        weight: Vec3::ONE,
        key: psurf_core::estimator::mis::PathKey {
            vertex: 0,
            member: 0,
            length: 2,
        },
    }
}

/// fog-room's JSON `t` with its quad light replaced by the light `json`.
pub fn with_light(t: &str, json: &str) -> String {
    let start = t
        .find(
            r#"{
      "type": "quad",
      "corner": [-0.25, 1.98, -0.25]"#,
        )
        .expect("the light");
    let end = start + t[start..].find('}').unwrap() + 1;
    format!("{}{json}{}", &t[..start], &t[end..])
}

/// A random stream index from a test's name (FNV-1a), so that the tests a
/// macro generates per kind each draw their own numbers, fixed whatever
/// else the file holds.
pub fn name_stream(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A scratch folder for a test's files, `psurf-TAG-…` in the system's
/// temporary folder, removed with everything in it when the value is
/// dropped (when the test ends, passing or failing). It reads as the
/// folder's path.
pub struct Scratch(tempfile::TempDir);

/// A new [`Scratch`] folder.
pub fn scratch(tag: &str) -> Scratch {
    Scratch(
        tempfile::Builder::new()
            .prefix(&format!("psurf-{tag}-"))
            .tempdir()
            .expect("create a scratch folder"),
    )
}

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
