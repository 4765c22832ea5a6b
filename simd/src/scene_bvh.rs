//! Scene intersection: an obvhs BVH2, or for small scenes the flat 8-wide
//! layout of [`crate::scene_flat`].

use crate::scene_flat::{FLAT_MAX_PRIMITIVES, FlatScene};
use glam::Vec3A;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb as OAabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::ray::{Ray as ORay, RayHit};
use psurf_core::geometry::{Ray, Shape};
use psurf_core::lanes::LaneSet;
use psurf_core::math::max_abs;
use psurf_core::scene::{Primitive, SceneGeometry, SurfaceHit, intersect_each};

/// Reciprocal direction components are capped at this magnitude (as in
/// Embree), so that axis-parallel rays give large-but-finite slab distances
/// and `0 · ∞ = NaN` never reaches the box test. obvhs's own `safe_inverse`
/// caps at 1/ε ≈ 8e6, which can cull boxes far along near-axis rays.
pub(crate) const INV_DIR_CAP: f32 = 1.0e18;

/// Boxes are padded by this fraction of their coordinates' magnitude, so that
/// the f32 slab test never culls a box whose primitive the exact
/// intersection routine would accept (flat boxes of axis-aligned quads).
const BOX_PAD_REL: f32 = 1.0e-6;

/// Scene intersection over the primitives, in one of the layouts of
/// [`SceneLayout`]; the hierarchies reorder the primitives so that their
/// slots index them directly.
pub struct SceneBvh {
    accel: Accel,
    prims: Vec<Primitive>,
}

/// The structure [`SceneBvh`] traverses.
enum Accel {
    /// No primitives.
    Empty,
    Flat(FlatScene),
    Bvh2(Bvh2),
    Wide(CwBvh),
    /// The first `big` primitives flat, the others in the CWBVH (slot `i`
    /// is primitive `big + i`).
    Hybrid {
        flat: FlatScene,
        big: usize,
        rest: CwBvh,
    },
}

/// How [`SceneBvh`] lays out the primitives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneLayout {
    /// Flat up to [`FLAT_MAX_PRIMITIVES`] primitives, else
    /// [`SceneLayout::Hybrid`] (`scene_intersect` in
    /// `benches/benches/kernels.rs`: the CWBVH has 1.8x the BVH2's
    /// closest-hit rate on a 205k-triangle mesh, 2.9x on 128 quads; the same
    /// occlusion rate on the mesh).
    Auto,
    /// Always a BVH2.
    Bvh2,
    /// Always flat (every primitive tested for every ray).
    Flat,
    /// obvhs's 8-wide compressed BVH (CWBVH, built by its PLOC builder).
    CwBvh,
    /// The largest quads and triangles (the walls of a room: boxes of at
    /// least [`BIG_AREA_FRACTION`] of the scene's, at most
    /// [`BIG_MAX_PRIMITIVES`]) in the flat layout, tested first, the others
    /// in a CWBVH (the CWBVH alone where there are none). A wall's box
    /// overlaps every node beside it, so the hierarchy's rays visit it from
    /// everywhere; tested flat, 8 at a time, it is one group per ray, and
    /// the distance it gives shortens the walk through the rest.
    Hybrid,
}

/// A quad or triangle whose box has at least this fraction of the scene's
/// box area goes into the flat part of [`SceneLayout::Hybrid`].
pub const BIG_AREA_FRACTION: f32 = 1.0 / 64.0;

/// The flat part of [`SceneLayout::Hybrid`] holds at most this many
/// primitives (four groups of 8).
pub const BIG_MAX_PRIMITIVES: usize = 32;

/// Half the surface area of a box.
fn half_area(b: &OAabb) -> f32 {
    let e = b.max - b.min;
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The indices of the primitives [`SceneLayout::Hybrid`] tests flat: the
/// largest quads and triangles, by box area, down to [`BIG_AREA_FRACTION`]
/// of the scene's and at most [`BIG_MAX_PRIMITIVES`], in the given order.
fn big_primitives(prims: &[Primitive]) -> Vec<usize> {
    let scene = prims.iter().fold(OAabb::empty(), |a, p| a.union(&to_oaabb(p)));
    let floor = BIG_AREA_FRACTION * half_area(&scene);
    let mut big: Vec<(f32, usize)> = prims
        .iter()
        .enumerate()
        .filter(|(_, p)| !matches!(p.shape, Shape::Sphere { .. }))
        .map(|(i, p)| (half_area(&to_oaabb(p)), i))
        .filter(|&(a, _)| a >= floor)
        .collect();
    big.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    big.truncate(BIG_MAX_PRIMITIVES);
    let mut big: Vec<usize> = big.into_iter().map(|(_, i)| i).collect();
    big.sort_unstable();
    big
}

/// Whether the scene's bounding box has a finite surface area in f32: the
/// BVH builders' SAH costs overflow otherwise (obvhs's CWBVH conversion then
/// indexes out of bounds), so such scenes (coordinates beyond about 1e18)
/// are intersected flat, which any coordinates suit.
fn sah_finite(prims: &[Primitive]) -> bool {
    let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
    for p in prims {
        let b = to_oaabb(p);
        lo = lo.min(b.min);
        hi = hi.max(b.max);
    }
    let e = hi - lo;
    (e.x * e.y + e.y * e.z + e.z * e.x).is_finite()
}

fn to_oaabb(p: &Primitive) -> OAabb {
    let b = p.shape.bounds();
    let pad = BOX_PAD_REL * max_abs(b.min).max(max_abs(b.max)) + f32::MIN_POSITIVE;
    OAabb::new(Vec3A::from(b.min - pad), Vec3A::from(b.max + pad))
}

/// An obvhs ray over `[0, tmax]` with a capped reciprocal direction.
pub fn obvhs_ray(ray: &Ray, tmax: f32) -> ORay {
    obvhs_ray_segment(ray, 0.0, tmax)
}

/// The reciprocal of a direction, each component capped at ±1e18.
#[inline]
pub fn inv_dir(d: glam::Vec3) -> glam::Vec3 {
    let inv = |d: f32| {
        if d.abs() * INV_DIR_CAP < 1.0 {
            INV_DIR_CAP.copysign(d)
        } else {
            1.0 / d
        }
    };
    glam::Vec3::new(inv(d.x), inv(d.y), inv(d.z))
}

/// An obvhs ray over `[tmin, tmax]` with a capped reciprocal direction.
pub fn obvhs_ray_segment(ray: &Ray, tmin: f32, tmax: f32) -> ORay {
    ORay {
        origin: Vec3A::from(ray.o),
        direction: Vec3A::from(ray.d),
        inv_direction: Vec3A::from(inv_dir(ray.d)),
        tmin,
        tmax,
    }
}

impl SceneBvh {
    /// Builds the scene's intersector ([`SceneLayout::Auto`]).
    pub fn new(prims: &[Primitive]) -> Self {
        Self::with_layout(prims, SceneLayout::Auto)
    }

    /// Builds the scene's intersector in `layout`.
    pub fn with_layout(prims: &[Primitive], layout: SceneLayout) -> Self {
        if prims.is_empty() {
            return SceneBvh {
                accel: Accel::Empty,
                prims: Vec::new(),
            };
        }
        let layout = match layout {
            SceneLayout::Auto if prims.len() <= FLAT_MAX_PRIMITIVES || !sah_finite(prims) => SceneLayout::Flat,
            SceneLayout::Auto => SceneLayout::Hybrid,
            l => l,
        };
        let boxes = || prims.iter().map(to_oaabb).collect::<Vec<OAabb>>();
        let mut time = core::time::Duration::default();
        // The hierarchies' primitive indices name the input's primitives.
        let reorder = |indices: &[u32]| indices.iter().map(|&i| prims[i as usize]).collect();
        match layout {
            SceneLayout::Flat | SceneLayout::Auto => SceneBvh {
                accel: Accel::Flat(FlatScene::new(prims)),
                prims: prims.to_vec(),
            },
            SceneLayout::CwBvh => {
                let wide = build_cwbvh(&boxes(), BvhBuildParams::medium_build(), &mut time);
                SceneBvh {
                    prims: reorder(&wide.primitive_indices),
                    accel: Accel::Wide(wide),
                }
            }
            SceneLayout::Hybrid => {
                let big = big_primitives(prims);
                if big.is_empty() || big.len() == prims.len() {
                    return Self::with_layout(prims, SceneLayout::CwBvh);
                }
                // The others by index (not copied: a million primitives are
                // 50 MB), their boxes, and the CWBVH over them.
                let mut is_big = vec![false; prims.len()];
                big.iter().for_each(|&i| is_big[i] = true);
                let rest: Vec<u32> = (0..prims.len() as u32).filter(|&i| !is_big[i as usize]).collect();
                let boxes: Vec<OAabb> = rest.iter().map(|&i| to_oaabb(&prims[i as usize])).collect();
                let wide = build_cwbvh(&boxes, BvhBuildParams::medium_build(), &mut time);
                drop(boxes);
                let mut ordered: Vec<Primitive> = Vec::with_capacity(big.len() + wide.primitive_indices.len());
                ordered.extend(big.iter().map(|&i| prims[i]));
                ordered.extend(wide.primitive_indices.iter().map(|&i| prims[rest[i as usize] as usize]));
                SceneBvh {
                    accel: Accel::Hybrid {
                        flat: FlatScene::new(&ordered[..big.len()]),
                        big: big.len(),
                        rest: wide,
                    },
                    prims: ordered,
                }
            }
            SceneLayout::Bvh2 => {
                let bvh = build_bvh2(&boxes(), BvhBuildParams::medium_build(), &mut time);
                SceneBvh {
                    prims: reorder(&bvh.primitive_indices),
                    accel: Accel::Bvh2(bvh),
                }
            }
        }
    }

    /// The primitives that can block a segment whose end points lie in the
    /// medium box `bounds`: those whose bounds reach into the box's interior.
    /// Surfaces on the box's faces (the walls of a room the medium fills)
    /// cannot, so shadow rays of moved photon segments skip them.
    pub fn interior_primitives(prims: &[Primitive], bounds: Option<&psurf_core::geometry::Aabb>) -> Vec<Primitive> {
        match bounds {
            None => prims.to_vec(),
            Some(b) => prims
                .iter()
                .filter(|p| {
                    let pb = p.shape.bounds();
                    pb.max.cmpgt(b.min).all() && pb.min.cmplt(b.max).all()
                })
                .copied()
                .collect(),
        }
    }

    /// The primitives, in BVH order (as given, when flat).
    pub fn primitives(&self) -> &[Primitive] {
        &self.prims
    }

    /// The nearest of `best` (the flat walls' hit of a hybrid layout, or
    /// `None`) and the hierarchy's hits in `(0, tmax)`, `tmax` already
    /// shortened to `best`'s distance.
    #[inline]
    fn hierarchy_hit(&self, ray: &Ray, tmax: f32, mut best: Option<SurfaceHit>) -> Option<SurfaceHit> {
        let first = match &self.accel {
            Accel::Hybrid { big, .. } => *big,
            _ => 0,
        };
        let mut hit = RayHit::none();
        let mut test = |r: &ORay, slot: usize| {
            let p = &self.prims[first + slot];
            match p.shape.intersect(ray, 0.0, r.tmax) {
                Some(h) => {
                    best = Some(SurfaceHit {
                        t: h.t,
                        n: h.n,
                        material: p.material,
                    });
                    h.t
                }
                None => f32::INFINITY,
            }
        };
        match &self.accel {
            Accel::Empty | Accel::Flat(_) => {}
            Accel::Bvh2(b) => {
                b.ray_traverse(obvhs_ray(ray, tmax), &mut hit, &mut test);
            }
            Accel::Wide(w) | Accel::Hybrid { rest: w, .. } => {
                w.ray_traverse(obvhs_ray(ray, tmax), &mut hit, &mut test);
            }
        }
        best
    }
}

impl SceneGeometry for SceneBvh {
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        match &self.accel {
            Accel::Empty => None,
            Accel::Flat(f) => f.intersect(&self.prims, ray, tmax),
            Accel::Hybrid { flat, big, .. } => {
                let best = flat.intersect(&self.prims[..*big], ray, tmax);
                self.hierarchy_hit(ray, best.map_or(tmax, |h| h.t), best)
            }
            Accel::Bvh2(_) | Accel::Wide(_) => self.hierarchy_hit(ray, tmax, None),
        }
    }

    /// The flat layout tests the 8 rays against one primitive at a time
    /// ([`FlatScene::intersect_lanes`]); the others trace ray by ray. On
    /// the hybrid layout the walls' packet test and the hierarchy ray by
    /// ray took 0.6% more instructions per path-traced sample of
    /// fog-furnished than rays one by one; flat, fog-room's took 1.2% fewer.
    fn intersect_lanes(&self, rays: &[Ray; 8], tmax: f32, lanes: LaneSet) -> [Option<SurfaceHit>; 8] {
        match &self.accel {
            Accel::Flat(f) => f.intersect_lanes(&self.prims, rays, tmax, lanes),
            _ => intersect_each(self, rays, tmax, lanes),
        }
    }

    fn occluded(&self, ray: &Ray, tmax: f32) -> bool {
        let first = match &self.accel {
            Accel::Hybrid { flat, big, .. } => {
                if flat.occluded(&self.prims[..*big], ray, tmax) {
                    return true;
                }
                *big
            }
            _ => 0,
        };
        let test = |r: &ORay, slot: usize| {
            self.prims[first + slot]
                .shape
                .intersect(ray, 0.0, r.tmax)
                .map_or(f32::INFINITY, |h| h.t)
        };
        match &self.accel {
            Accel::Empty => false,
            Accel::Flat(f) => f.occluded(&self.prims, ray, tmax),
            Accel::Bvh2(b) => !b.ray_traverse_miss(obvhs_ray(ray, tmax), test),
            Accel::Wide(w) | Accel::Hybrid { rest: w, .. } => !w.ray_traverse_miss(obvhs_ray(ray, tmax), test),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use psurf_core::geometry::Shape;
    use psurf_core::rng::Rng;
    use psurf_core::sampling::uniform_sphere;
    use psurf_core::scene::Material;
    use psurf_core::{Rgb, Vec3};

    /// `prims` in the flat, BVH2, CWBVH and hybrid layouts.
    fn every_layout(prims: &[Primitive]) -> [SceneBvh; 4] {
        [
            SceneLayout::Flat,
            SceneLayout::Bvh2,
            SceneLayout::CwBvh,
            SceneLayout::Hybrid,
        ]
        .map(|l| SceneBvh::with_layout(prims, l))
    }

    /// 300 random quads, triangles and spheres (of distinct materials)
    /// inside the six walls of a box.
    fn walled_scene() -> Vec<Primitive> {
        let mut rng = Rng::new(5, 0);
        let mut p = |k: f32| (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * k;
        let prims: Vec<Primitive> = (0..300)
            .map(|i| Primitive {
                shape: match i % 3 {
                    0 => Shape::Quad {
                        corner: p(4.0),
                        edge_u: p(0.5),
                        edge_v: p(0.5),
                    },
                    1 => {
                        let a = p(4.0);
                        Shape::Triangle {
                            p: [a, a + p(0.5), a + p(0.5)],
                        }
                    }
                    _ => Shape::Sphere {
                        center: p(4.0),
                        radius: 0.1,
                    },
                },
                material: Material::Diffuse(Rgb::splat(i as f32)),
            })
            .collect();
        let mut prims = prims;
        for (k, (corner, u, v)) in [
            (Vec3::splat(-3.0), Vec3::X * 6.0, Vec3::Z * 6.0),
            (Vec3::splat(-3.0), Vec3::Y * 6.0, Vec3::X * 6.0),
            (Vec3::splat(-3.0), Vec3::Z * 6.0, Vec3::Y * 6.0),
            (Vec3::splat(3.0), Vec3::X * -6.0, Vec3::Y * -6.0),
            (Vec3::splat(3.0), Vec3::Y * -6.0, Vec3::Z * -6.0),
            (Vec3::splat(3.0), Vec3::Z * -6.0, Vec3::X * -6.0),
        ]
        .into_iter()
        .enumerate()
        {
            prims.insert(
                40 * k,
                Primitive {
                    shape: Shape::Quad {
                        corner,
                        edge_u: u,
                        edge_v: v,
                    },
                    material: Material::Diffuse(Rgb::splat(-(k as f32))),
                },
            );
        }
        prims
    }

    /// The layouts give the same nearest distance and normal (bit for
    /// bit: every layout ends in the same primitive tests) and the same
    /// occlusion, on 300 random quads, triangles and spheres inside the six
    /// walls of a box (which the hybrid layout tests flat).
    #[test]
    fn layouts_agree() {
        let prims = walled_scene();
        assert_eq!(
            big_primitives(&prims),
            [0, 40, 80, 120, 160, 200],
            "the walls are the big ones"
        );
        let layouts = every_layout(&prims);
        assert!(matches!(layouts[3].accel, Accel::Hybrid { big: 6, .. }));
        let mut rng = Rng::new(6, 0);
        let mut hits = 0;
        for k in 0..5000 {
            let o = (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 4.0;
            let ray = Ray::new(o, uniform_sphere(rng.uniform2()));
            let tmax = if k % 2 == 0 { f32::INFINITY } else { 1.0 };
            let h: Vec<_> = layouts
                .iter()
                .map(|g| g.intersect(&ray, tmax).map(|h| (h.t.to_bits(), h.n)))
                .collect();
            assert!(
                h.iter().all(|x| *x == h[0]),
                "ray {k}: flat {:?}, bvh2 {:?}, cwbvh {:?}, hybrid {:?}",
                h[0],
                h[1],
                h[2],
                h[3]
            );
            hits += h[0].is_some() as u32;
            let occ: Vec<bool> = layouts.iter().map(|g| g.occluded(&ray, tmax)).collect();
            assert!(occ.iter().all(|&o| o == occ[0]), "ray {k}: occlusion {occ:?}");
            assert_eq!(occ[0], h[0].is_some(), "ray {k}");
        }
        assert!(hits > 400, "only {hits} hits");
    }

    /// Every layout's 8-ray closest hits equal its one-ray hits lane by
    /// lane, bit for bit (distance, normal, material), in the lanes asked
    /// for, and nothing in the others: packets of camera-like rays from one
    /// point in a narrow cone (neighbours hit the same primitive) and of
    /// random rays, with random lane masks and both finite and infinite
    /// `tmax`.
    #[test]
    fn packet_hits_equal_ray_hits() {
        let prims = walled_scene();
        let layouts = every_layout(&prims);
        let seed = 7;
        let mut rng = Rng::new(seed, 0);
        let mut hits = 0;
        for k in 0..1500 {
            let o = (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 4.0;
            let axis = uniform_sphere(rng.uniform2());
            let rays: [Ray; 8] = core::array::from_fn(|_| {
                let d = if k % 2 == 0 {
                    (axis + uniform_sphere(rng.uniform2()) * 0.02).normalize()
                } else {
                    uniform_sphere(rng.uniform2())
                };
                let o = if k % 4 == 3 {
                    (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 4.0
                } else {
                    o
                };
                Ray::new(o, d)
            });
            let mask = if k % 3 == 0 {
                LaneSet::ALL
            } else {
                LaneSet::from_bits(rng.next_u32() & 0xff)
            };
            let tmax = if k % 5 == 4 { 1.0 } else { f32::INFINITY };
            for (g, layout) in layouts.iter().enumerate() {
                let packet = layout.intersect_lanes(&rays, tmax, mask);
                for l in 0..8 {
                    let want = if mask.contains(l) {
                        layout.intersect(&rays[l], tmax)
                    } else {
                        None
                    };
                    let key = |h: Option<SurfaceHit>| {
                        h.map(|h| (h.t.to_bits(), h.n.to_array().map(f32::to_bits), h.material))
                    };
                    assert_eq!(
                        key(packet[l]),
                        key(want),
                        "seed {seed}, packet {k}, layout {g}, lane {l}"
                    );
                    hits += want.is_some() as u32;
                }
            }
        }
        assert!(hits > 10_000, "only {hits} hits");
    }

    /// A scene too large for f32 bounding-box areas (a triangle at 1e38,
    /// beside 100 near the origin) is intersected flat: no panic in the
    /// builders, and the near triangles are hit as the flat scan hits them.
    #[test]
    fn huge_scenes_fall_back_to_flat() {
        let tri = |y: f32| Primitive {
            shape: Shape::Triangle {
                p: [
                    Vec3::new(-1.0, y, -1.0),
                    Vec3::new(1.0, y, -1.0),
                    Vec3::new(0.0, y, 1.0),
                ],
            },
            material: Material::Diffuse(Rgb::splat(0.5)),
        };
        let mut prims: Vec<Primitive> = (0..100).map(|i| tri(i as f32 * 0.01)).collect();
        prims.push(tri(1e38));
        let auto = SceneBvh::new(&prims);
        assert!(matches!(auto.accel, Accel::Flat(_)));
        let flat = SceneBvh::with_layout(&prims, SceneLayout::Flat);
        let ray = Ray::new(Vec3::new(0.0, 5.0, 0.0), Vec3::new(0.0, -1.0, 0.0));
        let (a, b) = (auto.intersect(&ray, f32::INFINITY), flat.intersect(&ray, f32::INFINITY));
        assert_eq!(a.map(|h| h.t.to_bits()), b.map(|h| h.t.to_bits()));
        assert!((a.unwrap().t - (5.0 - 0.99)).abs() < 1e-5);
    }
}
