//! A BVH over photon-primitive bounds (obvhs BVH2, walked directly),
//! answering "every primitive whose box a camera-ray segment crosses". Each
//! primitive sits in exactly one leaf, so a crossing is reported once.

use crate::scene_bvh::inv_dir;
use glam::Vec3A;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb as OAabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::bvh2::node::Bvh2Node;
use psurf_core::Rgb;
use psurf_core::estimator::beam::BeamPrim;
use psurf_core::estimator::plane::{self, PlaneHot, PlanePrim};
use psurf_core::estimator::point::PointPrim;
use psurf_core::estimator::{EvalContext, Primitives, Segment};
use psurf_core::geometry::Aabb;
use psurf_core::math::max_abs;
use psurf_core::scene::SceneGeometry;

/// Primitives of one type in BVH order, with their BVH.
pub struct PrimBvh<P> {
    nodes: Vec<Bvh2Node>,
    depth: usize,
    /// The primitives, in BVH order.
    pub prims: Vec<P>,
}

/// Stack size below which traversal keeps its stack in an array.
const ARRAY_STACK: usize = 128;

fn tree_depth(nodes: &[Bvh2Node]) -> usize {
    let mut depth = 0;
    let mut stack = vec![(0u32, 1usize)];
    while let Some((i, d)) = stack.pop() {
        depth = depth.max(d);
        let n = &nodes[i as usize];
        if n.prim_count == 0 {
            stack.push((n.first_index, d + 1));
            stack.push((n.first_index + 1, d + 1));
        }
    }
    depth
}

/// BVH build settings for photon primitives: large, heavily overlapping
/// boxes (a camera ray overlaps a good part of all planes), so leaves are
/// allowed many primitives, which are then tested in one contiguous run.
pub const PHOTON_BUILD: BvhBuildParams = BvhBuildParams {
    max_prims_per_leaf: 16,
    collapse_traversal_cost: 6.0,
    ..BvhBuildParams::fast_build()
};

impl<P: Copy> PrimBvh<P> {
    /// Builds the BVH over `bounds` of each primitive (reordering them).
    pub fn new(prims: Vec<P>, bounds: impl Fn(&P) -> Aabb, params: BvhBuildParams) -> Self {
        if prims.is_empty() {
            return PrimBvh {
                nodes: Vec::new(),
                depth: 0,
                prims,
            };
        }
        let boxes: Vec<OAabb> = prims
            .iter()
            .map(|p| {
                let b = bounds(p);
                let pad = 1.0e-6 * max_abs(b.min).max(max_abs(b.max)) + f32::MIN_POSITIVE;
                OAabb::new(Vec3A::from(b.min - pad), Vec3A::from(b.max + pad))
            })
            .collect();
        let mut time = core::time::Duration::default();
        let bvh: Bvh2 = build_bvh2(&boxes, params, &mut time);
        let prims = bvh.primitive_indices.iter().map(|&i| prims[i as usize]).collect();
        let depth = tree_depth(&bvh.nodes);
        PrimBvh {
            nodes: bvh.nodes,
            depth,
            prims,
        }
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// The BVH nodes (obvhs layout: node 0 is the root; an inner node's
    /// children are `first_index` and `first_index + 1`; a leaf holds
    /// primitives `first_index .. first_index + prim_count`).
    pub fn nodes(&self) -> &[Bvh2Node] {
        &self.nodes
    }

    /// Calls `f` with the index (into `prims`) of every primitive whose box
    /// overlaps the segment `[s_min, s_max]`.
    #[inline]
    pub fn for_each_candidate(&self, seg: &Segment, mut f: impl FnMut(usize)) {
        if self.nodes.is_empty() {
            return;
        }
        let o = Vec3A::from(seg.ray.o);
        let inv = Vec3A::from(inv_dir(seg.ray.d));
        let (t0, t1) = (seg.s_min, seg.s_max);
        let mut visit = |stack: &mut dyn Stack| {
            stack.push(0);
            while let Some(i) = stack.pop() {
                let n = &self.nodes[i as usize];
                let ta = (n.aabb.min - o) * inv;
                let tb = (n.aabb.max - o) * inv;
                let near = ta.min(tb).max_element().max(t0);
                let far = ta.max(tb).min_element().min(t1);
                if near > far {
                    continue;
                }
                if n.prim_count > 0 {
                    for p in n.first_index..n.first_index + n.prim_count {
                        f(p as usize);
                    }
                } else {
                    stack.push(n.first_index + 1);
                    stack.push(n.first_index);
                }
            }
        };
        if self.depth < ARRAY_STACK {
            let mut s = ArrayStack {
                data: [0; ARRAY_STACK],
                len: 0,
            };
            visit(&mut s);
        } else {
            let mut s = Vec::with_capacity(self.depth + 1);
            visit(&mut s);
        }
    }
}

/// Every photon primitive of a pass, by type, each type with its own BVH.
pub struct PhotonBvh {
    /// Planes (cold data, in BVH order).
    pub planes: PrimBvh<PlanePrim>,
    /// The planes' intersection data, in the same order.
    pub plane_hot: Vec<PlaneHot>,
    /// Beams.
    pub beams: PrimBvh<BeamPrim>,
    /// Points.
    pub points: PrimBvh<PointPrim>,
}

/// Counters of one segment evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub struct EvalCounters {
    /// Rays traced (shadow rays of moved photon segments).
    pub rays: u64,
    /// Ray–primitive tests.
    pub tests: u64,
}

impl PhotonBvh {
    /// Builds the BVHs.
    pub fn new(prims: Primitives) -> Self {
        let planes = PrimBvh::new(prims.planes, PlanePrim::bounds, PHOTON_BUILD);
        let plane_hot = planes.prims.iter().map(PlanePrim::hot).collect();
        PhotonBvh {
            planes,
            plane_hot,
            beams: PrimBvh::new(prims.beams, BeamPrim::bounds, PHOTON_BUILD),
            points: PrimBvh::new(prims.points, PointPrim::bounds, PHOTON_BUILD),
        }
    }

    /// Total number of primitives.
    pub fn len(&self) -> usize {
        self.planes.len() + self.beams.len() + self.points.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The radiance arriving along a camera segment from every primitive.
    pub fn radiance<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        counters: &mut EvalCounters,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut tests = 0u64;
        let mut rays = 0u64;
        self.planes.for_each_candidate(seg, |i| {
            tests += 1;
            if let Some(hit) = plane::intersect(&self.plane_hot[i], &seg.ray, seg.s_min, seg.s_max) {
                l += plane::shade(ctx, &self.planes.prims[i], hit, seg, &mut rays);
            }
        });
        self.beams.for_each_candidate(seg, |i| {
            tests += 1;
            l += self.beams.prims[i].eval(ctx.medium, seg);
        });
        self.points.for_each_candidate(seg, |i| {
            tests += 1;
            l += self.points.prims[i].eval(ctx.medium, seg);
        });
        counters.tests += tests;
        counters.rays += rays;
        l
    }
}

trait Stack {
    fn push(&mut self, v: u32);
    fn pop(&mut self) -> Option<u32>;
}

struct ArrayStack {
    data: [u32; ARRAY_STACK],
    len: usize,
}

impl Stack for ArrayStack {
    #[inline]
    fn push(&mut self, v: u32) {
        self.data[self.len] = v;
        self.len += 1;
    }
    #[inline]
    fn pop(&mut self) -> Option<u32> {
        (self.len > 0).then(|| {
            self.len -= 1;
            self.data[self.len]
        })
    }
}

impl Stack for Vec<u32> {
    #[inline]
    fn push(&mut self, v: u32) {
        Vec::push(self, v)
    }
    #[inline]
    fn pop(&mut self) -> Option<u32> {
        Vec::pop(self)
    }
}
