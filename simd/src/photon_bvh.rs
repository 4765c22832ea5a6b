//! A BVH over photon-primitive bounds (obvhs BVH2, walked directly),
//! answering "every primitive whose box a camera-ray segment crosses". Each
//! primitive sits in exactly one leaf, so a crossing is reported once.

use crate::packet::RayPacket8;
use crate::plane_packets::{PacketHits, PlaneBlock, intersect_packet, intersect8, shade_packet};
use crate::scene_bvh::inv_dir;
use crate::surface_packets::PacketSurface;
use glam::Vec3A;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb as OAabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::bvh2::node::Bvh2Node;
use psurf_core::Rgb;
use psurf_core::estimator::plane::{self, PlaneHit, PlaneHot, PlanePrim};
use psurf_core::estimator::{Bounded, EvalContext, Primitives, Segment, Surface};
use psurf_core::geometry::Aabb;
use psurf_core::lanes::LaneSet;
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

/// Build settings for planes, whose leaves are tested 8 at a time: larger
/// leaves still (measured on fog-room, 64x64, 20k photon paths, one thread:
/// leaves of up to 8, 16, 32, 64, 128 planes took 9.5, 7.2, 6.1, 5.3, 5.9 s).
pub const PLANE_BUILD: BvhBuildParams = BvhBuildParams {
    max_prims_per_leaf: 64,
    collapse_traversal_cost: 24.0,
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
        self.for_each_leaf(seg, |first, count| {
            for p in first..first + count {
                f(p as usize);
            }
        });
    }

    /// Calls `f(first, count)` for every leaf whose box overlaps the segment
    /// (none for a segment with a NaN component, which crosses nothing).
    #[inline]
    pub fn for_each_leaf(&self, seg: &Segment, mut f: impl FnMut(u32, u32)) {
        if seg.has_nan() {
            return;
        }
        let o = Vec3A::from(seg.ray.o);
        let inv = Vec3A::from(inv_dir(seg.ray.d));
        let (t0, t1) = (seg.s_min, seg.s_max);
        self.traverse(
            |n| {
                let ta = (n.aabb.min - o) * inv;
                let tb = (n.aabb.max - o) * inv;
                let near = ta.min(tb).max_element().max(t0);
                let far = ta.max(tb).min_element().min(t1);
                (near <= far).then_some(())
            },
            |first, count, ()| f(first, count),
        );
    }

    /// Calls `f(first, count, lanes)` for every leaf whose box some live lane
    /// of the packet overlaps; `lanes` are those lanes. Leaves come
    /// in the same order as [`PrimBvh::for_each_leaf`] visits them for each
    /// lane alone.
    #[inline]
    pub fn for_each_leaf8(&self, pkt: &RayPacket8, f: impl FnMut(u32, u32, LaneSet)) {
        if pkt.live.is_empty() {
            return;
        }
        self.traverse(
            |n| {
                let lanes = pkt.hit_box(n.aabb.min.to_array(), n.aabb.max.to_array());
                lanes.any().then_some(lanes)
            },
            f,
        );
    }

    /// Depth-first traversal: `test` decides whether to enter a node (and
    /// what to pass to its leaf), `leaf` gets `(first, count, test result)`.
    /// The stack is an array up to [`ARRAY_STACK`] deep, else a `Vec`; the
    /// walk is generic over it (through `dyn Stack` each push and pop was a
    /// call).
    #[inline]
    fn traverse<M>(&self, mut test: impl FnMut(&Bvh2Node) -> Option<M>, mut leaf: impl FnMut(u32, u32, M)) {
        if self.nodes.is_empty() {
            return;
        }
        if self.depth < ARRAY_STACK {
            let mut s = ArrayStack {
                data: [0; ARRAY_STACK],
                len: 0,
            };
            walk(&self.nodes, &mut s, &mut test, &mut leaf);
        } else {
            let mut s = Vec::with_capacity(self.depth + 1);
            walk(&self.nodes, &mut s, &mut test, &mut leaf);
        }
    }
}

/// Planes in a BVH whose leaves hold whole blocks of 8 ([`PlaneBlock`]):
/// one camera ray is tested against 8 planes at a time.
pub struct PlaneBvh {
    /// Leaves index blocks: `first_index` is the first block, `prim_count` the number of blocks.
    tree: PrimBvh<PlanePrim>,
    blocks: Vec<PlaneBlock>,
    /// The same planes one by one (for packets: one plane against 8 rays),
    /// padding lanes included (with an infinite threshold).
    hot: Vec<PlaneHot>,
}

impl PlaneBvh {
    /// Builds the BVH and packs each leaf's planes into blocks of 8; the cold
    /// data of lane `l` of block `b` is `prims()[8 b + l]` (padding lanes
    /// repeat a real plane and never hit).
    pub fn new(prims: Vec<PlanePrim>) -> Self {
        let mut tree = PrimBvh::new(prims, Bounded::bounds, PLANE_BUILD);
        let mut blocks = Vec::new();
        let mut cold = Vec::new();
        let mut hots = Vec::new();
        for n in tree.nodes.iter_mut() {
            if n.prim_count == 0 {
                continue;
            }
            let leaf = &tree.prims[n.first_index as usize..(n.first_index + n.prim_count) as usize];
            let first_block = blocks.len() as u32;
            for chunk in leaf.chunks(8) {
                let hot: Vec<PlaneHot> = chunk.iter().map(PlanePrim::hot).collect();
                blocks.push(PlaneBlock::new(&hot));
                hots.extend_from_slice(&hot);
                hots.extend(std::iter::repeat_n(
                    PlaneHot {
                        min_det: f32::INFINITY,
                        ..hot[0]
                    },
                    8 - chunk.len(),
                ));
                cold.extend_from_slice(chunk);
                cold.extend(std::iter::repeat_n(chunk[0], 8 - chunk.len()));
            }
            n.first_index = first_block;
            n.prim_count = blocks.len() as u32 - first_block;
        }
        tree.prims = cold;
        PlaneBvh {
            tree,
            blocks,
            hot: hots,
        }
    }

    /// Number of stored lanes (planes plus padding).
    pub fn lanes(&self) -> usize {
        self.tree.prims.len()
    }

    /// Calls `f(plane, hit)` for every plane the segment crosses.
    #[inline]
    pub fn for_each_hit(&self, seg: &Segment, tests: &mut u64, mut f: impl FnMut(&PlanePrim, PlaneHit)) {
        self.tree.for_each_leaf(seg, |first, count| {
            for b in first..first + count {
                *tests += 8;
                let hits = intersect8(&self.blocks[b as usize], &seg.ray, seg.s_min, seg.s_max);
                for l in hits.mask {
                    f(&self.tree.prims[8 * b as usize + l], hits.lane(l));
                }
            }
        });
    }
}

impl PlaneBvh {
    /// [`PlaneBvh::for_each_hit`] with psurf-core's scalar test, one plane at
    /// a time (the reference the 8-wide paths are measured against; same
    /// hits in the same order).
    #[inline]
    pub fn for_each_hit_scalar(&self, seg: &Segment, tests: &mut u64, mut f: impl FnMut(&PlanePrim, PlaneHit)) {
        self.tree.for_each_leaf(seg, |first, count| {
            for i in 8 * first as usize..8 * (first + count) as usize {
                let h = &self.hot[i];
                if h.min_det == f32::INFINITY {
                    continue;
                }
                *tests += 1;
                if let Some(hit) = plane::intersect(h, &seg.ray, seg.s_min, seg.s_max) {
                    f(&self.tree.prims[i], hit);
                }
            }
        });
    }

    /// Calls `f(plane, hits, lanes)` for every plane some live lane of the
    /// packet crosses (`lanes`: those that do), in the order
    /// [`PlaneBvh::for_each_hit`] finds them for each lane alone.
    #[inline]
    pub fn for_each_plane8(
        &self,
        pkt: &RayPacket8,
        tests: &mut u64,
        mut f: impl FnMut(&PlanePrim, &PacketHits, LaneSet),
    ) {
        self.tree.for_each_leaf8(pkt, |first, count, lanes| {
            for i in 8 * first as usize..8 * (first + count) as usize {
                let h = &self.hot[i];
                if h.min_det == f32::INFINITY {
                    continue;
                }
                *tests += lanes.count() as u64;
                let hits = intersect_packet(h, pkt);
                let mask = hits.mask & lanes;
                if mask.any() {
                    f(&self.tree.prims[i], &hits, mask);
                }
            }
        });
    }
}

/// [`PhotonBvh`] from psurf-core's table of primitive types: the planes in
/// their own [`PlaneBvh`], every other type in a [`PrimBvh`].
macro_rules! photon_bvh {
    ("planes" planes: $plane:ty, $plane_doc:literal; $($feature:literal $field:ident: $ty:ty, $doc:literal;)*) => {
        /// Every photon primitive of a pass, by type, each type with its own BVH.
        pub struct PhotonBvh {
            #[doc = $plane_doc]
            pub planes: PlaneBvh,
            /// Number of planes (without padding).
            pub plane_count: usize,
            $(
                #[doc = $doc]
                pub $field: PrimBvh<$ty>,
            )*
        }

        impl PhotonBvh {
            /// Builds the BVHs.
            pub fn new(prims: Primitives) -> Self {
                let plane_count = prims.planes.len();
                PhotonBvh {
                    planes: PlaneBvh::new(prims.planes),
                    plane_count,
                    $($field: PrimBvh::surfaces(prims.$field),)*
                }
            }

            /// Calls `v` with the BVH of every type but planes, in the order the
            /// radiance sums them.
            fn for_each_other(&self, v: &mut impl Visit) {
                $(v.visit(&self.$field);)*
            }
        }
    };
}

psurf_core::for_each_primitive_type!(photon_bvh);

impl<P: Surface> PrimBvh<P> {
    /// Builds the BVH of photon surfaces over their bounds.
    pub fn surfaces(prims: Vec<P>) -> Self {
        PrimBvh::new(prims, P::bounds, PHOTON_BUILD)
    }

    /// The radiance the surfaces add along a camera segment.
    #[inline]
    pub fn radiance<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        counters: &mut EvalCounters,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        let (mut tests, mut rays) = (0u64, 0u64);
        self.for_each_candidate(seg, |i| {
            tests += 1;
            l += self.prims[i].eval(ctx, seg, &mut rays);
        });
        counters.tests += tests;
        counters.rays += rays;
        l
    }
}

impl<P: PacketSurface> PrimBvh<P> {
    /// The radiance the surfaces add along each live segment of a packet,
    /// lane by lane equal to [`PrimBvh::radiance`] of that segment alone:
    /// the packet walks the BVH once, each primitive runs
    /// [`PacketSurface::eval8`] (its 8-ray crossing test and shading), and
    /// each lane sums its crossings in the single-ray order (leaves,
    /// primitives, roots).
    #[inline]
    pub fn radiance8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        pkt: &RayPacket8,
        segs: &[Option<Segment>; 8],
        counters: &mut EvalCounters,
    ) -> [Rgb; 8] {
        let mut l = [Rgb::ZERO; 8];
        if self.prims.is_empty() {
            return l;
        }
        let (mut tests, mut rays) = (0u64, 0u64);
        self.for_each_leaf8(pkt, |first, count, lanes| {
            for p in &self.prims[first as usize..(first + count) as usize] {
                tests += lanes.count() as u64;
                p.eval8(ctx, pkt, segs, lanes, &mut l, &mut rays);
            }
        });
        counters.tests += tests;
        counters.rays += rays;
        l
    }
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
    /// Total number of primitives.
    pub fn len(&self) -> usize {
        self.plane_count + self.others_len()
    }

    /// Number of spinning-surface primitives.
    pub fn surface_count(&self) -> usize {
        self.others_len() - self.beams.len() - self.points.len()
    }

    /// Number of primitives other than planes.
    fn others_len(&self) -> usize {
        struct Count(usize);
        impl Visit for Count {
            fn visit<P: PacketSurface>(&mut self, bvh: &PrimBvh<P>) {
                self.0 += bvh.len();
            }
        }
        let mut c = Count(0);
        self.for_each_other(&mut c);
        c.0
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The radiance arriving along each live segment of a packet, lane by
    /// lane equal to [`PhotonBvh::radiance`] of that segment alone (same hits,
    /// same order). Every primitive type is traversed by the packet and
    /// tested 8 rays at a time ([`crate::surface_packets`]; toroids cull 8 lanes at
    /// a time and solve per remaining lane).
    pub fn radiance8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        segs: &[Option<Segment>; 8],
        counters: &mut EvalCounters,
    ) -> [Rgb; 8] {
        let pkt = RayPacket8::new(segs);
        let mut l = [Rgb::ZERO; 8];
        let mut tests = 0u64;
        let mut rays = 0u64;
        self.planes.for_each_plane8(&pkt, &mut tests, |p, hits, mask| {
            shade_packet(ctx, p, hits, mask, segs, &mut l, &mut rays);
        });
        counters.tests += tests;
        counters.rays += rays;
        if self.len() > self.plane_count {
            // Per lane, the same sums in the same order as
            // `radiance_others` of the lane's segment alone.
            struct Packet<'a, 'c, G: SceneGeometry + ?Sized> {
                ctx: &'a EvalContext<'c, G>,
                pkt: &'a RayPacket8,
                segs: &'a [Option<Segment>; 8],
                counters: &'a mut EvalCounters,
                sum: [Rgb; 8],
            }
            impl<G: SceneGeometry + ?Sized> Visit for Packet<'_, '_, G> {
                fn visit<P: PacketSurface>(&mut self, bvh: &PrimBvh<P>) {
                    let part = bvh.radiance8(self.ctx, self.pkt, self.segs, self.counters);
                    for (o, p) in self.sum.iter_mut().zip(part) {
                        *o += p;
                    }
                }
            }
            let mut others = Packet {
                ctx,
                pkt: &pkt,
                segs,
                counters,
                sum: [Rgb::ZERO; 8],
            };
            self.for_each_other(&mut others);
            for (lane, o) in l.iter_mut().zip(others.sum) {
                *lane += o;
            }
        }
        l
    }

    /// Everything but the planes.
    fn radiance_others<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        counters: &mut EvalCounters,
    ) -> Rgb {
        struct Single<'a, 'c, G: SceneGeometry + ?Sized> {
            ctx: &'a EvalContext<'c, G>,
            seg: &'a Segment,
            counters: &'a mut EvalCounters,
            sum: Rgb,
        }
        impl<G: SceneGeometry + ?Sized> Visit for Single<'_, '_, G> {
            fn visit<P: PacketSurface>(&mut self, bvh: &PrimBvh<P>) {
                self.sum += bvh.radiance(self.ctx, self.seg, self.counters);
            }
        }
        let mut others = Single {
            ctx,
            seg,
            counters,
            sum: Rgb::ZERO,
        };
        self.for_each_other(&mut others);
        others.sum
    }

    /// [`PhotonBvh::radiance`] with scalar kernels only (planes one at a
    /// time instead of 8 per test): what `--no-simd` renders with.
    pub fn radiance_scalar<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        counters: &mut EvalCounters,
    ) -> Rgb {
        self.radiance_with(ctx, seg, counters, true)
    }

    /// The radiance arriving along a camera segment from every primitive,
    /// one ray at a time (planes tested 8 per instruction,
    /// [`crate::plane_packets::intersect8`]: the single-ray path for incoherent rays).
    pub fn radiance<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        counters: &mut EvalCounters,
    ) -> Rgb {
        self.radiance_with(ctx, seg, counters, false)
    }

    /// One segment: planes with the scalar test or 8 at a time, then the rest.
    #[inline]
    fn radiance_with<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        counters: &mut EvalCounters,
        scalar: bool,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut tests = 0u64;
        let mut rays = 0u64;
        let mut add = |p: &PlanePrim, hit| l += plane::shade(ctx, p, hit, seg, &mut rays);
        if scalar {
            self.planes.for_each_hit_scalar(seg, &mut tests, &mut add);
        } else {
            self.planes.for_each_hit(seg, &mut tests, &mut add);
        }
        counters.tests += tests;
        counters.rays += rays;
        l + self.radiance_others(ctx, seg, counters)
    }
}

/// Something done with each per-type BVH ([`PhotonBvh::for_each_other`]).
trait Visit {
    fn visit<P: PacketSurface>(&mut self, bvh: &PrimBvh<P>);
}

/// [`PrimBvh::traverse`]'s walk from the root over the stack `stack`.
#[inline(always)]
fn walk<M>(
    nodes: &[Bvh2Node],
    stack: &mut impl Stack,
    test: &mut impl FnMut(&Bvh2Node) -> Option<M>,
    leaf: &mut impl FnMut(u32, u32, M),
) {
    stack.push(0);
    while let Some(i) = stack.pop() {
        let n = &nodes[i as usize];
        let Some(m) = test(n) else { continue };
        if n.prim_count > 0 {
            leaf(n.first_index, n.prim_count, m);
        } else {
            stack.push(n.first_index + 1);
            stack.push(n.first_index);
        }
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
