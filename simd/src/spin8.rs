//! Packet shading of spheres, cones, disks and cylinders: the lanes of a packet that cross
//! one primitive share its photon path, so their MIS weights differ only in
//! the moved last segments. [`shade_spin`] prepares each crossing lane by
//! lane (psurf-core's `prepare`, with its shadow ray) and weighs the lanes
//! together in [`F8`] lanes: every member's scaled normal and proxy over 8
//! rays, the unmoved segments' free-flight densities once.
//!
//! Lane by lane the result equals `Surface::shade`: the weight is the same
//! f32 operations on the same numbers as `psurf_core::estimator::mis::weight`
//! (the proxies of spheres, cones, disks, cylinders and planes over
//! segments 1 and 2), and the scalar weight where a lane's proxies
//! underflow, or where the set has a member these proxies do not cover.

use crate::lanes8::{F8, lanes};
use crate::surface8::for_lanes;
use psurf_core::estimator::mis::{self, Moved, PathKey, PathView};
use psurf_core::estimator::{Combine, EvalContext, Kind, Segment};
use psurf_core::lanes::{Lane, V3, cross, dot, map2, scale, splat3, sub};
use psurf_core::math::PI;
use psurf_core::scene::SceneGeometry;
use psurf_core::{Rgb, Vec3};

/// The most members [`weights`] weighs in lanes.
const SPIN_MIS_MAX: usize = 16;

/// The radiance the crossings `hits` (per lane in `lanes`, up to two) of one
/// sphere, cone, disk or cylinder add to the lanes of `out`: per lane the sum
/// `Surface::eval` forms, in the same order. `prepare` is the primitive's
/// contribution before MIS.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn shade_spin<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    key: PathKey,
    segs: &[Option<Segment>; 8],
    hits: &[[Option<f32>; 2]; 8],
    lanes_mask: u32,
    out: &mut [Rgb; 8],
    rays: &mut u64,
    prepare: impl Fn(&Segment, f32, &mut u64) -> Option<Moved>,
) {
    let mut local = [Rgb::ZERO; 8];
    for k in [0, 1] {
        // A crossing that adds nothing adds exactly +0, which leaves a sum
        // that starts at +0 unchanged: only the lanes with a contribution
        // are kept.
        let mut mv = [Moved::default(); 8];
        let mut live = 0u32;
        for_lanes(lanes_mask, |l| {
            if let (Some(seg), Some(s)) = (&segs[l], hits[l][k])
                && let Some(m) = prepare(seg, s, rays)
            {
                mv[l] = m;
                live |= 1 << l;
            }
        });
        if live == 0 {
            continue;
        }
        let w = weights(ctx, key, &mv, segs, live);
        for_lanes(live, |l| {
            local[l] += if w[l].is_nan() {
                let seg = segs[l].as_ref().expect("live lanes have segments");
                mis::weighted_moved(ctx, key, seg, Some(mv[l]))
            } else {
                mv[l].c * w[l]
            };
        });
    }
    for_lanes(lanes_mask, |l| {
        if segs[l].is_some() {
            out[l] += local[l];
        }
    });
}

/// Per lane in `live`, the MIS weight `mis::weighted` gives the moved path
/// `mv[l]`, or NaN where that lane takes `mis::weighted` itself: every lane
/// where the set is not one [`weights`] covers (the average, a member that
/// applies and is not a sphere, cone, disk, cylinder or plane over segments
/// 1 and 2, more than [`SPIN_MIS_MAX`] members), and lanes whose proxies
/// underflow (the log-space branch).
fn weights<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    key: PathKey,
    mv: &[Moved; 8],
    segs: &[Option<Segment>; 8],
    live: u32,
) -> [f32; 8] {
    let set = ctx.set;
    if set.members.len() == 1 {
        return [1.0; 8];
    }
    let scalar = [f32::NAN; 8];
    if set.combine != Combine::Mis {
        return scalar;
    }
    let (n, own) = (key.length as usize, key.member as usize);
    // The members that apply to a path of length n through no surface
    // vertex (`Kind::applies_to`), in order. All read at most segments 1
    // and 2, as `mis::weighted`'s path view does (`EstimatorSet::mis_depth`).
    let mut members = [(0usize, Kind::Cone); SPIN_MIS_MAX];
    let mut count = 0;
    for (m, k) in set.members.iter().enumerate() {
        if !k.applies(n) || k.surface_vertex() {
            continue;
        }
        let covered = match *k {
            Kind::Sphere | Kind::Cone | Kind::Disk | Kind::Cylinder => true,
            Kind::Plane { i, j } => i <= 2 && j <= 2,
            _ => false,
        };
        if !covered || count == SPIN_MIS_MAX {
            return scalar;
        }
        members[count] = (m, *k);
        count += 1;
    }
    if count <= 1 {
        return [1.0; 8];
    }
    let members = &members[..count];
    // The stored path as `mis::weighted` reads it; segment 2's direction
    // never moves here.
    let base = PathView::new(ctx.vertices, key.vertex as usize, n, 2, Vec3::ZERO, Vec3::ZERO);
    let medium = ctx.medium;
    let mut w1 = [[0.0f32; 8]; 3];
    let mut d = [[0.0f32; 8]; 3];
    let mut t = [[0.0f32; 8]; 2];
    for_lanes(live, |l| {
        let m = &mv[l];
        let dl = segs[l].as_ref().map_or(Vec3::ZERO, |s| s.ray.d);
        for c in 0..3 {
            w1[c][l] = m.w1[c];
            d[c][l] = dl[c];
        }
        t[0][l] = m.t1;
        t[1][l] = m.t2.unwrap_or(base.lens[2]);
    });
    // The free-flight densities of segments 1 and 2: once where every lane
    // has the same length (an unmoved segment), else per lane.
    let pdf = map2(t, |tk| {
        let first = tk[live.trailing_zeros() as usize];
        let mut same = true;
        for_lanes(live, |l| same &= tk[l].to_bits() == first.to_bits());
        let mut p = [0.0f32; 8];
        if same {
            p = [medium.distance_pdf(first); 8];
        } else {
            for_lanes(live, |l| p[l] = medium.distance_pdf(tk[l]));
        }
        F8(p.into())
    });
    let v = |a: [[f32; 8]; 3]| -> V3<F8> { a.map(|c| F8(c.into())) };
    let (w1, d) = (v(w1), v(d));
    let t1 = F8(t[0].into());
    let w2 = splat3::<F8>(base.dirs[2]);
    let dirs = [w1, w2];
    let azimuth = F8::splat(1.0 / (2.0 * PI));
    // p(μ_1) = 2π ρ(ω_2 · ω_1), only where a sphere or disk reads it.
    let polar = if members.iter().any(|(_, k)| matches!(k, Kind::Sphere | Kind::Disk)) {
        F8::splat(2.0 * PI) * medium.phase.eval_lanes(w2, w1)
    } else {
        F8::splat(f32::NAN)
    };
    let mut own_p = F8::splat(0.0);
    let mut sum = F8::splat(0.0);
    for &(m, k) in members {
        // `Kind::jacobian_and_dims` of these kinds, in lanes.
        let (jac, pa, pb) = match k {
            Kind::Sphere => (dot(scale(w1, t1 * t1), d).abs(), polar, azimuth),
            Kind::Cone => {
                let normal = scale(sub(w2, scale(w1, dot(w2, w1))), t1);
                (dot(normal, d).abs(), azimuth, pdf[0])
            }
            Kind::Disk => {
                let c = cross(w2, w1);
                (dot(scale(c, t1 / dot(c, c)), d).abs(), polar, pdf[0])
            }
            Kind::Cylinder => {
                let normal = scale(sub(w1, scale(w2, dot(w2, w1))), t1);
                (dot(normal, d).abs(), pdf[1], azimuth)
            }
            Kind::Plane { i, j } => {
                let normal = cross(dirs[i as usize - 1], dirs[j as usize - 1]);
                (dot(normal, d).abs(), pdf[i as usize - 1], pdf[j as usize - 1])
            }
            _ => unreachable!("members are checked above"),
        };
        let p = F8::splat(set.fractions[m]) * (jac / (pa * pb));
        sum = sum + p;
        if m == own {
            own_p = p;
        }
    }
    let (own_p, sum) = (lanes(own_p), lanes(sum));
    let mut out = scalar;
    for_lanes(live, |l| {
        if own_p[l] > 0.0 && own_p[l].is_finite() && sum[l].is_finite() {
            out[l] = own_p[l] / sum[l];
        }
    });
    out
}
