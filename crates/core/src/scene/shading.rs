//! Local geometry at a hit that every tracer shares (camera paths, gather
//! rays, photon paths): the shading frame, ray origins that leave the
//! surface on the right side, and visibility between two surface points.

use super::{Scene, SurfaceHit};
use crate::geometry::{Frame, offset_ray_origin, offset_ray_origin_in_lanes};
use glam::Vec3;

/// Shading frame at a hit, with the geometric normal for ray offsets.
#[derive(Clone, Copy)]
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

/// The largest `|wi·n_s| / |wi·n_g|` a photon estimate uses: light grazing
/// the geometric surface but not the shading one would otherwise be
/// weighted without bound (such photons are rare, their weight noise).
const MAX_SHADING_COSINE_RATIO: f32 = 10.0;

/// `|wi·n_s| / |wi·n_g|`, at most [`MAX_SHADING_COSINE_RATIO`]; exactly 1
/// where the shading normal is the geometric one.
pub(crate) fn shading_cosine_ratio(wi: Vec3, n_shading: Vec3, n_geo: Vec3) -> f32 {
    let (s, g) = (wi.dot(n_shading).abs(), wi.dot(n_geo).abs());
    if s == g {
        return 1.0;
    }
    if g > 0.0 {
        (s / g).min(MAX_SHADING_COSINE_RATIO)
    } else {
        0.0
    }
}

/// Offsets `p` to the side of the geometric normal that `dir` leaves on.
/// `scale`: see [`offset_ray_origin`].
#[inline]
pub(crate) fn spawn_origin(p: Vec3, n_geo: Vec3, dir: Vec3, scale: f32) -> Vec3 {
    offset_ray_origin(p, leaving_side(n_geo, dir), scale)
}

/// [`spawn_origin`] in a loop over path lanes that the compiler vectorises
/// (see [`offset_ray_origin_in_lanes`]).
#[inline(always)]
pub(crate) fn spawn_origin_in_lanes(p: Vec3, n_geo: Vec3, dir: Vec3, scale: f32) -> Vec3 {
    offset_ray_origin_in_lanes(p, leaving_side(n_geo, dir), scale)
}

/// `n_geo` turned to the side `dir` leaves on.
#[inline(always)]
fn leaving_side(n_geo: Vec3, dir: Vec3) -> Vec3 {
    if dir.dot(n_geo) >= 0.0 { n_geo } else { -n_geo }
}

/// The ray leaving `hit` in direction `dir` (`n_geo` on the side of the
/// shading frame), offset off the surface.
#[inline]
pub(crate) fn spawn_ray(hit: &SurfaceHit, n_geo: Vec3, dir: Vec3) -> crate::geometry::Ray {
    crate::geometry::Ray::new(spawn_origin(hit.p, n_geo, dir, hit.offset_scale), dir)
}

/// A hit's BSDF, shading frame, and `wo` in that frame.
#[inline(always)]
fn shading_of(scene: &Scene, hit: &SurfaceHit, wo: Vec3) -> (crate::material::Bsdf, ShadingPoint, Vec3) {
    let bsdf = scene.bsdf(hit);
    let sp = shading_point(hit, wo, bsdf.is_transmissive());
    let wo_l = sp.frame.to_local(wo);
    (bsdf, sp, wo_l)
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
#[derive(Clone, Copy)]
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
    /// What a lane of the path tracer's wavefront holds before its first
    /// hit, or once its path has ended: a black Lambertian at the origin,
    /// finite throughout, so the lanes' vector stage computes on it and
    /// discards the result.
    pub fn placeholder() -> ShadedHit {
        let frame = Frame::from_normal(Vec3::Z);
        ShadedHit {
            hit: SurfaceHit::placeholder(),
            bsdf: crate::material::Bsdf::Lambertian(crate::material::Lambertian {
                albedo: crate::Rgb::ZERO,
            }),
            sp: ShadingPoint { frame, n_geo: Vec3::Z },
            wo: Vec3::Z,
            wo_l: Vec3::Z,
        }
    }

    #[inline]
    pub fn new(scene: &Scene, hit: SurfaceHit, wo: Vec3) -> ShadedHit {
        let (bsdf, sp, wo_l) = shading_of(scene, &hit, wo);
        ShadedHit {
            hit,
            bsdf,
            sp,
            wo,
            wo_l,
        }
    }

    /// Shades the hit already in `self.hit` (as [`Self::new`] would), in
    /// place: for a hit that [`Scene::intersect_into`] wrote here.
    #[inline]
    pub fn shade_in_place(&mut self, scene: &Scene, wo: Vec3) {
        let (bsdf, sp, wo_l) = shading_of(scene, &self.hit, wo);
        (self.bsdf, self.sp, self.wo, self.wo_l) = (bsdf, sp, wo, wo_l);
    }

    /// The ray leaving this hit towards `dir` (world).
    pub fn spawn(&self, dir: Vec3) -> crate::geometry::Ray {
        spawn_ray(&self.hit, self.sp.n_geo, dir)
    }

    /// [`Self::spawn`] for a mirror or glass bounce: the ray carries the
    /// arriving ray's cone on ([`crate::geometry::Cone`]).
    pub fn spawn_specular(&self, dir: Vec3) -> crate::geometry::Ray {
        crate::geometry::Ray {
            cone: self.hit.cone,
            ..self.spawn(dir)
        }
    }

    /// `f(wo, wi)` for a world direction `wi`.
    pub fn eval(&self, wi: Vec3) -> crate::Rgb {
        self.bsdf.eval(self.wo_l, self.sp.frame.to_local(wi))
    }

    /// What one unit of a photon's flux arriving from `wi` reflects towards
    /// `wo`, per unit of geometric area: `f(wo, wi) · |wi·n_s| / |wi·n_g|`.
    /// A photon's flux is spread over the geometric surface (its density
    /// carries `|wi·n_g|`), while the radiance the path tracer measures
    /// weighs incident light by the shading normal's cosine; the ratio
    /// makes a photon estimate measure the same thing (Veach's thesis,
    /// §5.3, the shading-normal correction of particle tracing). Without
    /// it a normal-mapped surface under a caustic read ~5 % bright.
    pub fn eval_photon(&self, wi: Vec3) -> crate::Rgb {
        self.eval(wi) * shading_cosine_ratio(wi, self.sp.frame.n, self.sp.n_geo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Photons of a parallel beam from `wi` on a plane of geometric normal
    /// `n_g` arrive with flux per area `E_g = L |wi·n_g|`; through the ratio
    /// they read `L |wi·n_s|`, the irradiance the path tracer's light
    /// sampling weighs by the shading normal.
    #[test]
    fn photon_flux_per_geometric_area_becomes_the_shading_normals_irradiance() {
        let n_g = Vec3::Z;
        let n_s = Vec3::new(0.3, 0.0, 1.0).normalize();
        let l = 2.0;
        for wi in [
            Vec3::Z,
            Vec3::new(0.5, 0.2, 0.8).normalize(),
            Vec3::new(-0.6, 0.1, 0.4).normalize(),
        ] {
            let e_geo = l * wi.dot(n_g).abs();
            let read = e_geo * shading_cosine_ratio(wi, n_s, n_g);
            assert!((read - l * wi.dot(n_s).abs()).abs() < 1e-5, "{wi}: {read}");
        }
    }

    #[test]
    fn the_ratio_is_one_without_a_normal_map_and_bounded_at_grazing_light() {
        let wi = Vec3::new(0.3, -0.5, 0.81).normalize();
        assert_eq!(shading_cosine_ratio(wi, Vec3::Z, Vec3::Z), 1.0);
        assert_eq!(shading_cosine_ratio(wi, -Vec3::Z, Vec3::Z), 1.0);
        let n_s = Vec3::new(0.5, 0.0, 0.87).normalize();
        let grazing = Vec3::new(1.0, 0.0, 1e-6).normalize();
        assert_eq!(shading_cosine_ratio(grazing, n_s, Vec3::Z), MAX_SHADING_COSINE_RATIO);
        assert_eq!(shading_cosine_ratio(Vec3::X, n_s, Vec3::Z), 0.0);
    }
}
