//! Every photon surface's 8-ray crossing test (`PacketSurface::hits8`, and
//! the count `count8` of the render's lanes' test) against its scalar
//! `Surface::hits`, lane by lane and bit for bit (the
//! packet kernels run psurf-core's own formulas over 8 lanes; the zones of
//! adjacent spins and well-conditioned quartic toroids run their f32
//! kernels in lanes, thin quartic toroids cull lanes before the scalar f64
//! quartic): random rays,
//! rays aimed at the surface, axis-parallel and grazing rays, NaN and
//! infinite components, empty and zero-length intervals, and intervals
//! that end or start at a scalar crossing's distance or one f32 value either
//! side of it (the final range tests, after any refinement); dead lanes and
//! lanes outside the mask report nothing. The lane exp of the packet
//! contributions equals the scalar exp bit for bit, and so do the 8-wide
//! `max`, `min` and `safe_sqrt` (`maxps`, `minps`) the scalar selects.

use psurf_core::estimator::beam::BeamPrim;
use psurf_core::estimator::cone::ConePrim;
use psurf_core::estimator::cylinder::CylinderPrim;
use psurf_core::estimator::disk::DiskPrim;
use psurf_core::estimator::hyperboloid::HyperboloidPrim;
use psurf_core::estimator::light_cone::LightConePrim;
use psurf_core::estimator::light_plane::LightPlanePrim;
use psurf_core::estimator::light_sphere::LightSpherePrim;
use psurf_core::estimator::light_vertex::{Emitter, QuadLight};
use psurf_core::estimator::mis::PathKey;
use psurf_core::estimator::plane::{PLANE_MIN_SIN, PlaneHot, PlanePrim};
use psurf_core::estimator::point::PointPrim;
use psurf_core::estimator::sphere::SpherePrim;
use psurf_core::estimator::toroid::{Toroid, ToroidPrim};
use psurf_core::estimator::uv_surface::{UvSurfacePrim, UvTrianglePrim};
use psurf_core::estimator::{LightPlane, Segment};
use psurf_core::geometry::{Aabb, Ray};
use psurf_core::lanes::LaneSet;
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;
use psurf_core::{Rgb, Vec3};
use psurf_simd::packet::RayPacket8;
use psurf_simd::surface_packets::PacketSurface;

const KEY: PathKey = PathKey {
    vertex: 0,
    member: 0,
    length: 2,
};

fn bbox() -> Aabb {
    Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30))
}

fn point(rng: &mut Rng, k: f32) -> Vec3 {
    (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0) * k
}

fn seg(o: Vec3, d: Vec3, s0: f32, s1: f32) -> Segment {
    Segment {
        ray: Ray::new(o, d),
        s_min: s0,
        s_max: s1,
        s_enter: 0.0,
    }
}

/// Segments: random, aimed at `target`, aimed exactly at it with the
/// interval ending within 0.1% of it (`target` lies on the surface: a
/// crossing at an interval's end), axis-parallel, grazing along `along`
/// through `target`, and degenerate ones.
fn segments(rng: &mut Rng, target: Vec3, along: Vec3) -> Vec<Segment> {
    let mut v = Vec::new();
    for i in 0..24 {
        let o = point(rng, 6.0);
        v.push(seg(o, uniform_sphere(rng.uniform2()), 0.0, 20.0));
        v.push(seg(o, (target + point(rng, 0.3) - o).normalize(), 0.0, 20.0));
        let dist = (target - o).length();
        v.push(seg(o, (target - o) / dist, 0.0, dist * (0.999 + 0.002 * rng.uniform())));
        v.push(seg(o, [Vec3::X, Vec3::NEG_Y, Vec3::Z][i % 3], 0.0, 20.0));
        v.push(seg(target - along * 2.0, along, 0.0, 5.0));
    }
    v.push(seg(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X, 0.0, 10.0));
    v.push(seg(Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0), 0.0, 10.0));
    v.push(seg(Vec3::ZERO, Vec3::X, 3.0, 3.0));
    v.push(seg(Vec3::ZERO, Vec3::X, 5.0, 1.0));
    v
}

/// The camera-ray distances of a crossing (a beam's and a point's are
/// where the ray enters and leaves the kernel).
trait Distances {
    fn distances(&self) -> Vec<f32>;
}

macro_rules! distances {
    ($($t:ty => |$h:ident| $e:expr),* $(,)?) => {
        $(impl Distances for $t {
            fn distances(&self) -> Vec<f32> {
                let $h = self;
                $e
            }
        })*
    };
}

distances!(
    f32 => |h| vec![*h],
    psurf_core::estimator::plane::PlaneHit => |h| vec![h.s],
    psurf_core::estimator::hyperboloid::HyperboloidHit => |h| vec![h.s],
    psurf_core::estimator::toroid::ToroidHit => |h| vec![h.s],
    psurf_core::estimator::beam::BeamHit => |h| vec![h.s],
    psurf_core::estimator::point::PointHit => |h| vec![h.sa, h.sb],
);

/// Checks `prim`'s packet crossings against the scalar ones on `segs`, in
/// packets with every third lane dead and a mask that leaves out lane 7,
/// and again on segments made from those: each scalar crossing's distance
/// s, and the f32 values either side of it, as the interval's end and as
/// its start (where the kernels' final range tests decide, after any
/// refinement has moved the root); returns the number of crossings seen.
fn check<P: PacketSurface>(name: &str, prim: &P, segs: &[Segment]) -> usize
where
    P::Hits: IntoIterator<Item = Option<P::Hit>> + Clone,
    P::Hit: PartialEq + core::fmt::Debug + Distances,
{
    let mut ends = Vec::new();
    for seg in segs {
        for hit in prim.hits(seg).into_iter().flatten() {
            for s in hit.distances() {
                for e in [s.next_down(), s, s.next_up()] {
                    ends.push(Segment { s_max: e, ..*seg });
                    ends.push(Segment { s_min: e, ..*seg });
                }
            }
        }
    }
    let crossings = compare_lanes(name, prim, segs);
    compare_lanes(&format!("{name}, at interval ends"), prim, &ends);
    crossings
}

/// [`check`] on one list of segments.
fn compare_lanes<P: PacketSurface>(name: &str, prim: &P, segs: &[Segment]) -> usize
where
    P::Hits: IntoIterator<Item = Option<P::Hit>> + Clone,
    P::Hit: PartialEq + core::fmt::Debug,
{
    let mut crossings = 0;
    for (ci, chunk) in segs.chunks(8).enumerate() {
        let mut lanes = [None; 8];
        for (l, s) in chunk.iter().enumerate() {
            if (l + ci) % 3 != 0 {
                lanes[l] = Some(*s);
            }
        }
        let pkt = RayPacket8::new(&lanes);
        let mask = pkt.live & !LaneSet::lane(7);
        let got = prim.hits8(&pkt, &lanes, mask);
        let before = crossings;
        for l in 0..8 {
            let got: Vec<Option<P::Hit>> = got[l].clone().into_iter().collect();
            let want: Vec<Option<P::Hit>> = match &lanes[l] {
                Some(s) if mask.contains(l) => prim.hits(s).into_iter().collect(),
                _ => got.iter().map(|_| None).collect(),
            };
            assert_eq!(got, want, "{name}: chunk {ci}, lane {l}");
            crossings += want.iter().flatten().count();
        }
        // The count the render's 8-lane test gives (`count8`, what the
        // `render_leaves` benchmark times) is the scalar kernels' count.
        let counted = prim.count8(&pkt, &lanes, mask) as usize;
        assert_eq!(counted, crossings - before, "{name}: chunk {ci}, count8");
    }
    crossings
}

/// The random configuration every kind's case builds its primitive from: a
/// centre, a radius, an axis and a direction perpendicular to it.
struct Config {
    c: Vec3,
    r: f32,
    w: Vec3,
    along: Vec3,
}

impl Config {
    fn random(rng: &mut Rng) -> Self {
        let c = point(rng, 2.0);
        let r = 0.2 + 1.5 * rng.uniform();
        let w = uniform_sphere(rng.uniform2());
        Config {
            c,
            r,
            w,
            along: w.any_orthonormal_vector(),
        }
    }
}

/// Runs one kind's `case` over 60 random configurations (seed 37, the
/// stream from its name: `psurf_tests::name_stream`) and checks that its
/// rays crossed it often enough for the comparison to mean something.
fn lanes_equal_scalar(name: &str, stream: u64, case: impl Fn(&mut Rng, &Config) -> usize) {
    let seed = 37;
    let mut rng = Rng::new(seed, stream);
    let mut seen = 0;
    for _ in 0..60 {
        let cfg = Config::random(&mut rng);
        seen += case(&mut rng, &cfg);
    }
    assert!(
        seen > 200,
        "seed {seed}, stream {stream}: {name}: too few crossings ({seen})"
    );
}

/// One test per kind, `<kind>_lanes_equal_scalar`, each running its case
/// through [`lanes_equal_scalar`] (so `cargo test cone` runs the cone's).
macro_rules! lane_tests {
    ($($test:ident: $name:literal => $case:expr;)*) => {
        $(
            #[test]
            fn $test() {
                lanes_equal_scalar($name, psurf_tests::name_stream($name), $case);
            }
        )*
    };
}

lane_tests! {
    sphere_lanes_equal_scalar: "sphere" => |rng, &Config { c, r, w, along }| {
        let segs = segments(rng, c + w * r, along);
        let sphere = SpherePrim {
            center: c,
            radius: r,
            w2: w,
            weight: Rgb::ONE,
            bbox: bbox(),
            key: KEY,
        };
        check("sphere", &sphere, &segs)
    };
    light_sphere_lanes_equal_scalar: "light sphere" => |rng, &Config { c, r, w, along }| {
        let segs = segments(rng, c + w * r, along);
        let light_sphere = LightSpherePrim {
            center: c,
            radius: r,
            weight: Rgb::ONE,
            emitter: Emitter::Point,
            bbox: bbox(),
            key: KEY,
        };
        check("light sphere", &light_sphere, &segs)
    };
    uv_surface_lanes_equal_scalar: "uv-surface" => |rng, &Config { c, r, w, along }| {
        let segs = segments(rng, c + w * r, along);
        let uv = UvSurfacePrim {
            light_center: c - w * 0.4,
            radius: r,
            dir: w,
            t_hat: 0.4,
            weight: Rgb::ONE,
            bbox: bbox(),
            key: KEY,
        };
        check("uv-surface", &uv, &segs)
    };
    disk_lanes_equal_scalar: "disk" => |rng, &Config { c, r, w, along }| {
        let e_phi = along;
        let disk = DiskPrim {
            center: c,
            axis: w.cross(e_phi).normalize(),
            e_phi,
            normal: w,
            radius: r,
            weight: Rgb::ONE,
            bbox: bbox(),
            key: KEY,
        };
        let segs = segments(rng, c + e_phi * (0.5 * r), along);
        check("disk", &disk, &segs)
    };
    cylinder_lanes_equal_scalar: "cylinder" => |rng, &Config { c, w, along, .. }| {
        let mu = 2.0 * rng.uniform() - 1.0;
        let len1 = 0.3 + rng.uniform();
        let cyl = CylinderPrim {
            base: c,
            axis: w,
            mu,
            len1,
            radius: len1 * (1.0 - mu * mu).sqrt(),
            t2_min: 0.0,
            t2_max: 1.0 + rng.uniform(),
            weight: Rgb::ONE,
            bbox: bbox(),
            key: KEY,
        };
        let segs = segments(rng, c + w * (0.5 + len1 * mu) + along * cyl.radius, w);
        check("cylinder", &cyl, &segs)
    };
    // The photon planes through the packet interface the others have (the
    // BVH's block layout calls the same kernel per plane).
    plane_lanes_equal_scalar: "plane" => |rng, &Config { c, r, w, along }| {
        let (e_a, e_b) = (along * r, w * (0.3 + rng.uniform()));
        let plane = PlanePrim {
            o: c,
            e_a,
            e_b,
            a0: 0.0,
            len_a: e_a.length(),
            len_b: e_b.length(),
            weight: Rgb::ONE,
            key: KEY,
        };
        let segs = segments(rng, c + e_a * 0.5 + e_b * 0.5, e_a.normalize());
        check("plane", &plane, &segs)
    };
    light_plane_lanes_equal_scalar: "light plane" => |rng, &Config { c, r, w, along }| {
        let q = QuadLight::new(c, along * r, w.cross(along) * r);
        let (p1, e) = q.chord(c + q.edge_u * 0.5 + q.edge_v * 0.5, rng.uniform() * 3.0);
        let t_hat = 0.5 + rng.uniform();
        let lp = LightPlanePrim {
            hot: PlaneHot {
                o: p1,
                e_a: e,
                e_b: q.normal * t_hat,
                min_det: PLANE_MIN_SIN * e.length() * t_hat,
            },
            dir: q.normal,
            t_hat,
            chord: e.length(),
            weight: Rgb::ONE,
            light: q,
            form: LightPlane::UaCmis,
            bbox: bbox(),
            key: KEY,
        };
        let segs = segments(rng, p1 + e * 0.5 + q.normal * (0.5 * t_hat), e.normalize());
        check("light plane", &lp, &segs)
    };
    // Cones: wide, narrow and needle ones (μ near ±1), with rays grazing
    // along a generator and rays down the axis through the apex.
    cone_lanes_equal_scalar: "cone" => |rng, cfg| {
        let (cone, segs) = cone_and_rays(rng, cfg);
        check("cone", &cone, &segs)
    };
    light_cone_lanes_equal_scalar: "light cone" => |rng, cfg| {
        let (cone, segs) = cone_and_rays(rng, cfg);
        let light_cone = LightConePrim {
            apex: cone.apex,
            axis: cone.axis,
            mu: cone.mu,
            len: cone.len,
            // Half of them with a shortest crossing (as at a surface bounce),
            // so that lanes on both sides of it are compared.
            near: if rng.uniform() < 0.5 { 0.0 } else { cone.len * rng.uniform() },
            weight: Rgb::ONE,
            emitter: Emitter::Point,
            bbox: bbox(),
            key: KEY,
        };
        check("light cone", &light_cone, &segs)
    };
    // Hyperboloids: a generator at a random angle to the axis, some
    // perpendicular to it (a planar annulus), rays aimed at the generator,
    // along it, and parallel to the axis.
    hyperboloid_lanes_equal_scalar: "hyperboloid" => |rng, &Config { c, w, along, .. }| {
        let w1 = if rng.uniform() < 0.2 {
            along
        } else {
            uniform_sphere(rng.uniform2())
        };
        let x1 = c + point(rng, 1.0);
        let len = 0.5 + 2.0 * rng.uniform();
        let hyp = HyperboloidPrim {
            pivot: c,
            axis: w,
            x1,
            w1,
            len,
            weight: Rgb::ONE,
            bbox: bbox(),
            i: 2,
            key: KEY,
        };
        let mut segs = segments(rng, x1 + w1 * (0.5 * len), w1);
        segs.extend(segments(rng, x1 + w1 * (0.3 * len), w).into_iter().step_by(3));
        check("hyperboloid", &hyp, &segs)
    };
    // Moved triangles of mesh lights.
    uv_triangle_lanes_equal_scalar: "uv-triangle" => |rng, &Config { c, w, .. }| {
        let (e1, e2) = (point(rng, 1.0), point(rng, 1.0));
        let tri = UvTrianglePrim {
            p: [c, c + e1, c + e2],
            normal: e1.cross(e2).normalize(),
            dir: w,
            t_hat: 0.5,
            weight: Rgb::ONE,
            bbox: bbox(),
            key: KEY,
        };
        let segs = segments(rng, c + (e1 + e2) * 0.3, e1.normalize());
        check("uv-triangle", &tri, &segs)
    };
    // Toroids: a circle (normal a_j) revolved about (c, w), in f32 lanes
    // where the meridian is well conditioned, and the f64 form of the same
    // toroid, which culls with an f32 ball test before the scalar f64 quartic.
    toroid_lanes_equal_scalar: "toroid" => |rng, cfg| {
        let (toroid, segs) = toroid_and_rays(rng, cfg);
        check("toroid", &toroid, &segs)
    };
    toroid_f64_lanes_equal_scalar: "toroid (f64)" => |rng, cfg| {
        let (toroid, segs) = toroid_and_rays(rng, cfg);
        let f64_form = ToroidPrim {
            meridian: toroid.shape.meridian_f64(),
            ..toroid
        };
        check("toroid (f64)", &f64_form, &segs)
    };
    // A spherical zone (adjacent spins: the pivot on the circle's axis),
    // which runs the zone kernel in lanes.
    toroid_zone_lanes_equal_scalar: "toroid zone" => |rng, cfg| {
        let (toroid, _) = toroid_and_rays(rng, cfg);
        let shape = toroid.shape;
        let zone_shape = Toroid {
            pivot: shape.center - toroid.axis_j * (0.2 + rng.uniform()),
            zone: true,
            ..shape
        };
        let zone = ToroidPrim {
            shape: zone_shape,
            meridian: zone_shape.meridian(),
            ..toroid
        };
        assert!(zone.meridian.zone().is_some());
        let segs = segments(rng, shape.center + shape.e1 * shape.radius, toroid.axis_j.cross(shape.e1));
        check("toroid zone", &zone, &segs)
    };
    // Beams and points (kernel radius r / 4): the rays aimed within it.
    beam_lanes_equal_scalar: "beam" => |rng, &Config { c, r, w, along }| {
        let beam = BeamPrim {
            p0: c,
            dir: w,
            len: 2.0 * r,
            radius: 0.25 * r,
            weight: Rgb::ONE,
        };
        let segs = segments(rng, c + w * r, along);
        check("beam", &beam, &segs)
    };
    point_lanes_equal_scalar: "point" => |rng, &Config { c, r, w, along }| {
        let pt = PointPrim {
            pos: c,
            dir_in: w,
            radius: 0.25 * r,
            weight: Rgb::ONE,
        };
        let segs: Vec<Segment> = segments(rng, c, along)
            .into_iter()
            .map(|mut sg| {
                sg.ray.d = (c + point(rng, 0.1 * r) - sg.ray.o).normalize();
                sg
            })
            .collect();
        check("point", &pt, &segs)
    };
}

/// A cone (wide, narrow or a needle: μ near ±1) and rays grazing along a
/// generator and down the axis through the apex.
fn cone_and_rays(rng: &mut Rng, &Config { c, w, along, .. }: &Config) -> (ConePrim, Vec<Segment>) {
    let mu = match rng.uniform() {
        u if u < 0.2 => 1.0 - 1e-4 * rng.uniform(),
        u if u < 0.3 => -1.0 + 1e-4 * rng.uniform(),
        _ => 2.0 * rng.uniform() - 1.0,
    };
    let len = 0.5 + 2.0 * rng.uniform();
    let generator = (w * mu + along * (1.0 - mu * mu).max(0.0).sqrt()).normalize();
    let mut segs = segments(rng, c + generator * (0.5 * len), generator);
    segs.push(seg(c - w * 2.0, w, 0.0, 10.0));
    let cone = ConePrim {
        apex: c,
        axis: w,
        mu,
        len,
        weight: Rgb::ONE,
        bbox: bbox(),
        key: KEY,
    };
    (cone, segs)
}

/// A toroid of non-adjacent spins (i, j) = (3, 2) and rays aimed at its circle.
fn toroid_and_rays(rng: &mut Rng, &Config { c, w, .. }: &Config) -> (ToroidPrim, Vec<Segment>) {
    let aj = uniform_sphere(rng.uniform2());
    let e1 = aj.any_orthonormal_vector();
    let center = c + point(rng, 1.0);
    let shape = Toroid {
        pivot: c,
        axis: w,
        center,
        e1,
        e2: aj.cross(e1),
        radius: 0.1 + rng.uniform(),
        zone: false,
    };
    let toroid = ToroidPrim {
        shape,
        meridian: shape.meridian(),
        xj: center,
        axis_j: aj,
        cos0: 1.0,
        sin0: 0.0,
        weight: Rgb::ONE,
        bbox: bbox(),
        i: 3,
        j: 2,
        key: KEY,
    };
    let segs = segments(rng, center + e1 * shape.radius, aj.cross(e1));
    (toroid, segs)
}

/// The transmittances' `exp_lanes` and `exp_m1_lanes` over 8 lanes equal
/// their scalar forms bit for bit: random arguments of both signs with
/// |x| up to 256 (past both clamps) and a millionth of that, and the
/// special values (±0, ±∞, NaN, the ends of the normal range, the n = 128
/// step at 88.38, the edges of the reduction's |r| ≤ ln 2 / 2).
#[test]
fn exp_lanes_equal_the_scalar_exp_bit_for_bit() {
    use psurf_core::math::{exp_lanes, exp_m1_lanes};
    use psurf_simd::wide_lanes::{F8, lanes};
    let mut rng = Rng::new(47, 0);
    let special = [
        0.0,
        -0.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        88.72,
        88.73,
        88.38,
        -87.33,
        -87.34,
        1e-30,
        -1e-30,
        0.3465,
        -0.3466,
    ];
    let random = (0..80_000).map(|_| {
        let x = (rng.uniform() * 2.0 - 1.0) * 256.0f32.powf(rng.uniform());
        if rng.uniform() < 0.5 { x } else { x * 1e-6 }
    });
    let xs: Vec<f32> = special.into_iter().chain(random).collect();
    for chunk in xs.chunks(8) {
        let mut a = [0.0f32; 8];
        a[..chunk.len()].copy_from_slice(chunk);
        let x = F8(a.into());
        for (name, got, f) in [
            ("exp", lanes(exp_lanes(x)), exp_lanes::<f32> as fn(f32) -> f32),
            ("exp_m1", lanes(exp_m1_lanes(x)), exp_m1_lanes::<f32>),
        ] {
            for l in 0..8 {
                assert_eq!(got[l].to_bits(), f(a[l]).to_bits(), "{name}({}) lane {l}", a[l]);
            }
        }
    }
}

/// Special f32 values for the lane selects' bit-level tests: ±0, ±1,
/// ±2.5, ± a subnormal, ±MAX, ±∞ and NaN of both signs.
const SPECIAL: [f32; 14] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    2.5,
    -2.5,
    1e-40,
    -1e-40,
    f32::MAX,
    f32::MIN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
    -f32::NAN,
];

/// The 8-wide `max` and `min` (x86's `maxps` and `minps`) are the selects
/// `a > b ? a : b` and `a < b ? a : b` bit for bit, NaN and ±0 included,
/// over every ordered pair of special and ordinary values; `safe_sqrt` in
/// lanes equals the scalar one (0 for NaN and negative arguments).
#[test]
fn lane_max_min_and_safe_sqrt_equal_the_scalar_selects_bit_for_bit() {
    use psurf_core::lanes::{Lane, max, min};
    use psurf_simd::wide_lanes::{F8, lanes};
    let values = SPECIAL;
    let pairs: Vec<(f32, f32)> = values
        .iter()
        .flat_map(|&a| values.iter().map(move |&b| (a, b)))
        .collect();
    for chunk in pairs.chunks(8) {
        let (mut a, mut b) = ([0.0f32; 8], [0.0f32; 8]);
        for (l, &(x, y)) in chunk.iter().enumerate() {
            (a[l], b[l]) = (x, y);
        }
        let (x, y) = (F8(a.into()), F8(b.into()));
        let (hi, lo, root) = (lanes(max(x, y)), lanes(min(x, y)), lanes(x.safe_sqrt()));
        for l in 0..8 {
            let (p, q) = (a[l], b[l]);
            let want_hi = if p > q { p } else { q };
            let want_lo = if p < q { p } else { q };
            assert_eq!(hi[l].to_bits(), want_hi.to_bits(), "max({p}, {q})");
            assert_eq!(lo[l].to_bits(), want_lo.to_bits(), "min({p}, {q})");
            assert_eq!(max(p, q).to_bits(), want_hi.to_bits(), "scalar max({p}, {q})");
            assert_eq!(min(p, q).to_bits(), want_lo.to_bits(), "scalar min({p}, {q})");
            assert_eq!(root[l], p.safe_sqrt(), "safe_sqrt({p})");
        }
    }
}

/// `Lane::within` and `Lane::or_nan` (the kernels' root tests: the 8-wide
/// forms are unordered compares and bitwise ors, not the defining select)
/// keep a lane's value bit for bit where the scalar test passes and give a
/// NaN (of any bits) where it fails, over every ordered triple of special
/// values (NaN, ±0, ±∞, ±MAX, subnormals, ordinary values).
#[test]
fn lane_interval_tests_equal_the_scalar_select() {
    use psurf_core::lanes::Lane;
    use psurf_simd::wide_lanes::{F8, lanes};
    let values = SPECIAL;
    let n = values.len();
    let triples: Vec<[f32; 3]> = (0..n * n * n)
        .map(|k| [values[k / (n * n)], values[k / n % n], values[k % n]])
        .collect();
    let same = |got: f32, want: f32| got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan());
    let mut kept = 0;
    for chunk in triples.chunks(8) {
        let mut v = [[0.0f32; 8]; 3];
        for (l, t) in chunk.iter().enumerate() {
            for k in 0..3 {
                v[k][l] = t[k];
            }
        }
        let [s, lo, hi] = v.map(|x| F8(x.into()));
        let (inside, masked) = (lanes(s.within(lo, hi)), lanes(s.or_nan(s.gt(lo))));
        for (l, &[x, a, b]) in chunk.iter().enumerate() {
            let want = if x > a && x < b { x } else { f32::NAN };
            assert!(same(inside[l], want), "within({x}, {a}, {b}) = {}", inside[l]);
            assert!(same(x.within(a, b), want), "scalar within({x}, {a}, {b})");
            let want = if x > a { x } else { f32::NAN };
            assert!(same(masked[l], want), "or_nan({x}, {x} > {a}) = {}", masked[l]);
            kept += !want.is_nan() as u32;
        }
    }
    assert!(kept > 500, "too few kept lanes ({kept})");
}

/// The f64 lanes of the toroid's thin meridians and refinement
/// (`wide_lanes::D4`, `wide::f64x4`: `vdivpd`, `vsqrtpd` at x86-64-v3, two SSE2
/// halves at the baseline) give the scalar `f64` lane's results bit for
/// bit, over every ordered pair of special values (widened, with f64's own
/// extremes and a subnormal) and, for the three-operand forms, a third
/// operand: the operators, `sqrt`, `safe_sqrt`, `abs`, `copysign`,
/// `mul_add`, `diff_of_products`, the comparisons, `is_nan`, `select`,
/// `select_state`, `or_nan`, `max` and `min`; the halves and
/// masks `half64`, `half_mask` and `or_nan` that the packets build their
/// batches with; `widen`, `mask64` and the pair of halves (`D8`) the
/// packets refine in; and `narrow`, which rounds the results back to f32
/// lanes.
#[test]
fn f64_lanes_equal_the_scalar_f64_lane_bit_for_bit() {
    use psurf_core::lanes::Pair;
    use psurf_core::lanes::Real;
    use psurf_simd::wide_lanes::{D4, half_mask, half64, mask64, narrow, widen};
    let mut values: Vec<f64> = SPECIAL.iter().map(|&x| x as f64).collect();
    values.extend([
        f64::MAX,
        f64::MIN_POSITIVE / 4.0,
        -f64::EPSILON,
        1.0 + f64::EPSILON,
        3.0,
    ]);
    let pairs: Vec<(f64, f64)> = values
        .iter()
        .flat_map(|&a| values.iter().map(move |&b| (a, b)))
        .collect();
    let bits = |x: f64| x.to_bits();
    // NaN results may differ in their payload between instructions; the
    // scalar and lane forms must agree on everything else.
    let same = |got: f64, want: f64| bits(got) == bits(want) || (got.is_nan() && want.is_nan());
    for chunk in pairs.chunks(4) {
        let (mut a, mut b) = ([0.0f64; 4], [0.0f64; 4]);
        for (l, &(x, y)) in chunk.iter().enumerate() {
            (a[l], b[l]) = (x, y);
        }
        let (x, y) = (D4(a.into()), D4(b.into()));
        let z = D4::real(0.75);
        let ops = [
            x + y,
            x - y,
            x * y,
            x / y,
            -x,
            x.sqrt(),
            x.safe_sqrt(),
            x.abs(),
            x.copysign(y),
            D4::mul_add(x, y, z),
            D4::diff_of_products(x, y, z, x),
            D4::max(x, y),
            D4::min(x, y),
            D4::select_state(x.lt(y), x, y),
            x.or_nan(x.ge(y)),
        ]
        .map(|v| v.0.to_array());
        let masks = [x.le(y), x.lt(y), x.ge(y), x.gt(y), x.eq(y), x.is_nan()].map(|m| m.bits());
        let sel = D4::select(x.le(y), x, y).0.to_array();
        let narrowed = narrow(Pair(x, y)).0.to_array();
        // The pair of halves (`D8`) is each half's own result.
        let (p2, z2) = (Pair(x, y), Pair(z, z));
        let paired = [
            <Pair<D4> as Real>::mul_add(p2, p2, z2),
            <Pair<D4> as Real>::select(p2.lt(z2), p2, z2),
            <Pair<D4> as Real>::max(p2, z2),
            p2.safe_sqrt() / z2,
        ];
        let halves = [
            [D4::mul_add(x, x, z), D4::mul_add(y, y, z)],
            [D4::select(x.lt(z), x, z), D4::select(y.lt(z), y, z)],
            [D4::max(x, z), D4::max(y, z)],
            [x.safe_sqrt() / z, y.safe_sqrt() / z],
        ];
        for (p, [h0, h1]) in paired.iter().zip(halves) {
            for (got, want) in [(p.0, h0), (p.1, h1)] {
                let (got, want) = (got.0.to_array(), want.0.to_array());
                for l in 0..4 {
                    assert!(same(got[l], want[l]), "pair lane {l}: {} against {}", got[l], want[l]);
                }
            }
        }
        assert_eq!(
            <Pair<D4> as Real>::any(p2.gt(z2)),
            D4::any(x.gt(z)) || D4::any(y.gt(z)),
            "pair any"
        );
        for l in 0..chunk.len() {
            let (p, q) = (a[l], b[l]);
            let want = [
                p + q,
                p - q,
                p * q,
                p / q,
                -p,
                Real::sqrt(p),
                Real::safe_sqrt(p),
                Real::abs(p),
                Real::copysign(p, q),
                <f64 as Real>::mul_add(p, q, 0.75),
                <f64 as Real>::diff_of_products(p, q, 0.75, p),
                <f64 as Real>::max(p, q),
                <f64 as Real>::min(p, q),
                <f64 as Real>::select_state(p < q, p, q),
                Real::or_nan(p, p >= q),
            ];
            for (k, w) in want.into_iter().enumerate() {
                assert!(same(ops[k][l], w), "op {k} of ({p}, {q}): {} against {w}", ops[k][l]);
            }
            let want = [p <= q, p < q, p >= q, p > q, p == q, p.is_nan()];
            for (k, w) in want.into_iter().enumerate() {
                assert_eq!(masks[k] >> l & 1 == 1, w, "comparison {k} of ({p}, {q})");
            }
            assert!(same(sel[l], <f64 as Real>::select(p <= q, p, q)), "select({p} <= {q})");
            for (got, want) in [(narrowed[l], p as f32), (narrowed[l + 4], q as f32)] {
                assert!(
                    got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                    "narrow of ({p}, {q}): {got} against {want}"
                );
            }
        }
    }
    // The batches' inputs: widened lanes, masks from lane bits, NaN outside.
    let a: [f32; 8] = core::array::from_fn(|l| SPECIAL[l + 3]);
    for h in 0..2 {
        let got = half64(&a, h).0.to_array();
        for j in 0..4 {
            assert_eq!(bits(got[j]), bits(a[4 * h + j] as f64), "half64 lane {j} of half {h}");
        }
    }
    let wide = widen(&a);
    let wide = [wide.0.0.to_array(), wide.1.0.to_array()].concat();
    for (l, (&got, &want)) in wide.iter().zip(&a).enumerate() {
        assert_eq!(bits(got), bits(want as f64), "widen lane {l}");
    }
    for m in 0..256u32 {
        for h in 0..2 {
            assert_eq!(half_mask(m, h).bits(), m >> (4 * h) & 0xf, "half_mask({m:#x}, {h})");
        }
        let m8 = mask64(LaneSet::from_bits(m));
        assert_eq!(m8.0.bits() | m8.1.bits() << 4, m, "mask64({m:#x})");
    }
    for m in 0..16u32 {
        let kept = D4([1.0, 2.0, 3.0, 4.0].into()).or_nan(half_mask(m, 0)).0.to_array();
        for (j, v) in kept.into_iter().enumerate() {
            assert_eq!(v.is_nan(), m >> j & 1 == 0, "or_nan(half_mask({m:#x}, 0)) lane {j}");
        }
    }
}
