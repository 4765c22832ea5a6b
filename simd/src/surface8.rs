//! Photon surfaces against 8 rays at once: [`PacketSurface::hits8`] gives,
//! lane by lane, the crossings [`Surface::hits`] gives for that lane's
//! segment. Spheres (at medium vertices, lights and surfaces), uv-surfaces,
//! disks and cylinders run psurf-core's own kernels over [`F8`] lanes (one
//! formula, two widths); the quad-light planes run the plane packet kernel;
//! cones, hyperboloids, toroids and moved triangles test lane by lane with
//! the scalar kernel (their root polishing and f64 quartic branch per root).

use crate::lanes8::{F8, lanes, v8};
use crate::packet::RayPacket8;
use crate::plane8::intersect_packet;
use psurf_core::estimator::cone::ConePrim;
use psurf_core::estimator::cylinder::{self, CylinderPrim};
use psurf_core::estimator::disk::{self, DiskPrim};
use psurf_core::estimator::hyperboloid::HyperboloidPrim;
use psurf_core::estimator::light_cone::LightConePrim;
use psurf_core::estimator::light_plane::LightPlanePrim;
use psurf_core::estimator::light_sphere::LightSpherePrim;
use psurf_core::estimator::plane::PlaneHit;
use psurf_core::estimator::sphere::{self, SpherePrim};
use psurf_core::estimator::toroid::ToroidPrim;
use psurf_core::estimator::uv_surface::{UvSurfacePrim, UvTrianglePrim};
use psurf_core::estimator::{Segment, Surface};
use psurf_core::lanes::{Lane, splat3};

/// A photon surface with an 8-ray crossing test.
pub trait PacketSurface: Surface<Hits: Default> {
    /// Per lane in `lanes` (live lanes of `pkt`, whose segments are `segs`),
    /// the crossings of that lane's segment; other lanes are left empty.
    fn hits8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: u32) -> [Self::Hits; 8] {
        let _ = pkt;
        let mut out: [Self::Hits; 8] = Default::default();
        for_lanes(lanes, |l| {
            if let Some(seg) = &segs[l] {
                out[l] = self.hits(seg);
            }
        });
        out
    }
}

/// Calls `f` for every set bit of `mask`, lowest first.
#[inline(always)]
pub fn for_lanes(mut mask: u32, mut f: impl FnMut(usize)) {
    while mask != 0 {
        let l = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        f(l);
    }
}

/// Two roots per lane (NaN: none) as the scalar kernels' options.
#[inline(always)]
fn roots8(r: [F8; 2], lanes_mask: u32) -> [[Option<f32>; 2]; 8] {
    let (a, b) = (lanes(r[0]), lanes(r[1]));
    let mut out = [[None; 2]; 8];
    for_lanes(lanes_mask, |l| {
        out[l] = [a[l], b[l]].map(|s| (!s.is_nan()).then_some(s));
    });
    out
}

/// The sphere kernel of psurf-core over 8 lanes.
#[inline(always)]
fn sphere8(center: psurf_core::Vec3, radius: f32, pkt: &RayPacket8, lanes_mask: u32) -> [[Option<f32>; 2]; 8] {
    let r = sphere::intersect_lanes(
        splat3::<F8>(center),
        F8::splat(radius),
        v8(pkt.o),
        v8(pkt.d),
        F8(pkt.t_min),
        F8(pkt.t_max),
    );
    roots8(r, lanes_mask)
}

impl PacketSurface for SpherePrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: u32) -> [[Option<f32>; 2]; 8] {
        sphere8(self.center, self.radius, pkt, lanes)
    }
}

impl PacketSurface for LightSpherePrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: u32) -> [[Option<f32>; 2]; 8] {
        sphere8(self.center, self.radius, pkt, lanes)
    }
}

impl PacketSurface for UvSurfacePrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: u32) -> [[Option<f32>; 2]; 8] {
        sphere8(self.center(), self.radius, pkt, lanes)
    }
}

impl PacketSurface for DiskPrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes_mask: u32) -> [[Option<f32>; 2]; 8] {
        let s = disk::intersect_lanes(
            splat3::<F8>(self.center),
            splat3(self.normal),
            splat3(self.e_phi),
            F8::splat(self.radius),
            v8(pkt.o),
            v8(pkt.d),
            F8(pkt.t_min),
            F8(pkt.t_max),
        );
        roots8([s, F8::splat(f32::NAN)], lanes_mask)
    }
}

impl PacketSurface for CylinderPrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes_mask: u32) -> [[Option<f32>; 2]; 8] {
        let h0 = self.len1 * self.mu;
        let (h_min, h_max) = (self.t2_min + h0, self.t2_max + h0);
        let r = cylinder::intersect_lanes(
            splat3::<F8>(self.base),
            splat3(self.axis),
            F8::splat(self.radius),
            F8::splat(h_min),
            F8::splat(h_max),
            v8(pkt.o),
            v8(pkt.d),
            F8(pkt.t_min),
            F8(pkt.t_max),
        );
        roots8(r, lanes_mask)
    }
}

impl PacketSurface for LightPlanePrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes_mask: u32) -> [[Option<PlaneHit>; 1]; 8] {
        let hits = intersect_packet(&self.hot, pkt);
        let mut out = [[None]; 8];
        for_lanes(hits.mask & lanes_mask, |l| out[l] = [Some(hits.lane(l))]);
        out
    }
}

impl PacketSurface for ConePrim {}
impl PacketSurface for LightConePrim {}
impl PacketSurface for HyperboloidPrim {}
impl PacketSurface for ToroidPrim {}
impl PacketSurface for UvTrianglePrim {}
