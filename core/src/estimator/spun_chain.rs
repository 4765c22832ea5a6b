//! The shading shared by the kinds whose crossing spins the stored chain
//! x_i → x_{i-1} → … → x_1 rigidly about the vertex x_i (hyperboloids,
//! toroids; docs/math/hyperboloids.md, docs/math/toroids.md): from the
//! crossing, the spun directions ω_k* (2 ≤ k ≤ i) and the moved last
//! segment; one shadow ray per spun segment from x_i, then the last one
//! traced back from the merge vertex; the contribution; the MIS weight with
//! the spun directions written into the stored path. Written once, for the
//! scalar `Surface::shade` here and for the packet shading of `psurf-simd`,
//! over the same [`SpunChain`] methods.

use super::Shading;
use super::mis::{self, PathKey};
use crate::Rgb;
use crate::Vec3;
use crate::lanes::{Lane, V3, splat3, vec3};
use crate::medium::Medium;
use crate::photon::PhotonVertex;
use crate::scene::SceneGeometry;

/// A kind that spins the stored chain about x_i (its photon path from
/// [`mis::PathOrigin`]).
pub trait SpunChain: mis::PathOrigin {
    /// What the intersection test gives per crossing, in lanes of `L`:
    /// its distance s along the camera ray first, then the kind's own
    /// parameters ((s, t) for hyperboloids, (s, cos β, sin β) for toroids).
    type Roots<L: Lane>: Copy;
    /// A crossing in lanes of `L`, before its shadow rays.
    type Crossing<L: Lane>;

    /// The spin vertex's index i (the chain x_i → … → x_1 is spun).
    fn spin_index(&self) -> usize;
    /// x_i, where the spun chain starts.
    fn pivot(&self) -> Vec3;
    /// The crossing of the camera rays `o + s d` at the roots `r`.
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, r: Self::Roots<L>) -> Self::Crossing<L>;
    /// The crossing's merge vertex, its last segment as the MIS weights read
    /// it (the spun ω_1* and the moved or stored length t_1), its Jacobian
    /// and the lanes that add something (`verts`: the photon vertices).
    fn moved<L: Lane>(&self, x: &Self::Crossing<L>, verts: &[PhotonVertex]) -> mis::Crossing<L>;
    /// The length of the last segment's shadow ray, traced back from the
    /// merge vertex along -ω_1*.
    fn last_len<L: Lane>(&self, m: &mis::Crossing<L>, verts: &[PhotonVertex]) -> L;
    /// The spun direction ω_k* (2 ≤ k ≤ i) of the stored direction `v`.
    fn spun<L: Lane>(&self, x: &Self::Crossing<L>, k: usize, v: Vec3) -> V3<L>;
    /// The contribution before MIS of the crossing, for the camera
    /// directions `d` and camera segments of medium length `cam`.
    fn contribution<L: Lane>(
        &self,
        medium: &Medium,
        x: &Self::Crossing<L>,
        m: &mis::Crossing<L>,
        d: V3<L>,
        cam: L,
    ) -> V3<L>;
}

/// `Surface::shade` of a spun-chain kind: the radiance of its crossing at
/// the roots `r` (distance `s` along the segment `at` shades).
#[inline]
pub fn shade<P: SpunChain, G: SceneGeometry + ?Sized>(p: &P, at: &mut Shading<'_, G>, r: P::Roots<f32>, s: f32) -> Rgb {
    let (ctx, seg, rays) = (at.ctx, at.seg, &mut *at.rays);
    let d = splat3(seg.ray.d);
    let x = p.crossing::<f32>(splat3(seg.ray.o), d, r);
    let verts = ctx.vertices;
    let moved = p.moved(&x, verts);
    if !moved.ok {
        return Rgb::ZERO;
    }
    let (m, i) = (p.path_key().vertex as usize, p.spin_index());
    let mut dirs = [Vec3::ZERO; mis::MAX_DEPTH + 1];
    for (k, w) in dirs.iter_mut().enumerate().take(i + 1).skip(2) {
        *w = vec3(p.spun(&x, k, verts[m - k].dir));
    }
    let (y0, w1) = (vec3(moved.y0), vec3(moved.w1));
    let chain = (2..=i).rev().map(|k| (dirs[k], verts[m - k].t_hat));
    if !ctx.reconnect(p.pivot(), chain, y0, w1, p.last_len(&moved, verts), rays) {
        return Rgb::ZERO;
    }
    let c = vec3(p.contribution(ctx.medium, &x, &moved, d, s - seg.s_enter));
    weigh(ctx, p.path_key(), c, (y0, seg.ray.d), &dirs[2..=i], (w1, moved.t1))
}

/// The MIS-weighted contribution `c` of a re-connected crossing: merge
/// vertex `y0`, camera direction `d`, the spun ω_2* … ω_i* `turned` and the
/// last segment (`w1`, `t1`) written into the stored path.
#[inline]
pub fn weigh<G: SceneGeometry + ?Sized>(
    ctx: &super::EvalContext<'_, G>,
    key: PathKey,
    c: Rgb,
    (y0, d): (Vec3, Vec3),
    turned: &[Vec3],
    (w1, t1): (Vec3, f32),
) -> Rgb {
    mis::weighted(ctx, key, c, y0, d, |z| {
        z.dirs[2..2 + turned.len()].copy_from_slice(turned);
        z.set_last(w1, t1);
    })
}
