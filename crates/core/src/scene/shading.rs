//! Local geometry at a hit that every tracer shares (camera paths, gather
//! rays, photon paths): the shading frame, ray origins that leave the
//! surface on the right side, and visibility between two surface points.

use super::{Scene, SurfaceHit};
use crate::geometry::{Frame, offset_ray_origin};
use glam::Vec3;

/// Shading frame at a hit, with the geometric normal for ray offsets.
pub(crate) struct ShadingPoint {
    pub frame: Frame,
    /// Geometric normal on the side of `frame.n`.
    pub n_geo: Vec3,
}

/// Builds the frame: opaque BSDFs see the shading normal flipped to the
/// side of `wo` (two-sided); transmissive ones keep the surface's own side
/// so `wo.z < 0` means "inside".
pub(crate) fn shading_point(hit: &SurfaceHit, wo: Vec3, transmissive: bool) -> ShadingPoint {
    let (mut ns, mut ng) = (hit.n_shading, hit.n_geo);
    if !transmissive && wo.dot(ns) < 0.0 {
        ns = -ns;
        ng = -ng;
    }
    ShadingPoint {
        frame: Frame::from_normal(ns),
        n_geo: ng,
    }
}

/// Offsets `p` to the side of the geometric normal that `dir` leaves on.
/// `scale`: see [`offset_ray_origin`].
#[inline]
pub(crate) fn spawn_origin(p: Vec3, n_geo: Vec3, dir: Vec3, scale: f32) -> Vec3 {
    offset_ray_origin(p, if dir.dot(n_geo) >= 0.0 { n_geo } else { -n_geo }, scale)
}

/// The ray leaving `hit` in direction `dir` (`n_geo` on the side of the
/// shading frame), offset off the surface.
#[inline]
pub(crate) fn spawn_ray(hit: &SurfaceHit, n_geo: Vec3, dir: Vec3) -> crate::geometry::Ray {
    crate::geometry::Ray::new(spawn_origin(hit.p, n_geo, dir, hit.offset_scale), dir)
}

/// Unoccluded test between a surface point and a light sample point.
/// `scale` is the surface hit's [`SurfaceHit::offset_scale`].
pub(crate) fn visible(scene: &Scene, p: Vec3, n_geo: Vec3, scale: f32, q: Vec3, n_light: Vec3) -> bool {
    let d = q - p;
    let origin = spawn_origin(p, n_geo, d, scale);
    let target = if n_light == Vec3::ZERO {
        q
    } else {
        spawn_origin(q, n_light, -d, scale)
    };
    !scene.occluded(origin, target - origin, 1.0)
}

/// A hit ready to shade: its BSDF, shading frame and the direction back
/// along the arriving ray, in world and local coordinates.
pub(crate) struct ShadedHit {
    pub hit: SurfaceHit,
    pub bsdf: crate::material::Bsdf,
    pub sp: ShadingPoint,
    /// Towards where the ray came from (world).
    pub wo: Vec3,
    /// `wo` in the shading frame.
    pub wo_l: Vec3,
}

impl ShadedHit {
    pub fn new(scene: &Scene, hit: SurfaceHit, wo: Vec3) -> ShadedHit {
        let bsdf = scene.bsdf(&hit);
        let sp = shading_point(&hit, wo, bsdf.is_transmissive());
        let wo_l = sp.frame.to_local(wo);
        ShadedHit {
            hit,
            bsdf,
            sp,
            wo,
            wo_l,
        }
    }

    /// The ray leaving this hit towards `dir` (world).
    pub fn spawn(&self, dir: Vec3) -> crate::geometry::Ray {
        spawn_ray(&self.hit, self.sp.n_geo, dir)
    }

    /// `f(wo, wi)` for a world direction `wi`.
    pub fn eval(&self, wi: Vec3) -> crate::Rgb {
        self.bsdf.eval(self.wo_l, self.sp.frame.to_local(wi))
    }
}
