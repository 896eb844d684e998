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
    /// The normal map's shadowing of light at this point.
    pub bump: BumpShadowing,
}

/// Estevez et al.'s shadowing term for normal maps ("A Microfacet-Based
/// Shadowing Function to Solve the Bump Terminator Problem", Ray Tracing
/// Gems, 2019): a normal map tilted by θ_n from the surface's own normal
/// `n0` is read as a microfacet surface of roughness
/// `α² = min(tan²θ_n / 8, 1)`, whose Smith masking of light arriving at
/// θ_i from `n0` is `G = 2 / (1 + √(1 + α² tan²θ_i))`; every BSDF value
/// and sample weight at the point carries it. Mitsuba 3's `normalmap`
/// applies the same term, and Cycles one of the same kind (Chiang et al.
/// 2019): a steep normal map read without it is up to 20 % brighter than
/// both (`materials::normal_map`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BumpShadowing {
    /// The normal before the map, on the side of the shading frame's.
    pub n0: Vec3,
    /// `α²`; 0 without a normal map (the term is then exactly 1).
    pub alpha2: f32,
}

impl BumpShadowing {
    pub const NONE: BumpShadowing = BumpShadowing {
        n0: Vec3::Z,
        alpha2: 0.0,
    };

    fn new(n0: Vec3, ns: Vec3) -> BumpShadowing {
        BumpShadowing {
            n0,
            alpha2: (0.125 * tan2(ns.dot(n0))).min(1.0),
        }
    }

    /// The term for light arriving from (or leaving towards) `wi`, world
    /// space; written without a branch for the path tracer's lanes.
    #[inline(always)]
    pub fn factor(&self, wi: Vec3) -> f32 {
        2.0 / (1.0 + (1.0 + self.alpha2 * tan2(wi.dot(self.n0))).sqrt())
    }
}

/// `tan²θ` from `cos θ`, finite at grazing angles.
#[inline(always)]
fn tan2(cos: f32) -> f32 {
    let c2 = (cos * cos).max(1e-12);
    ((1.0 - c2) / c2).max(0.0)
}

/// Builds the frame: opaque surfaces are two-sided, transmissive ones keep
/// the surface's own side so `wo.z < 0` means "inside".
///
/// Without a normal map, an opaque surface is seen from the side of the
/// shading normal that `wo` is on (both normals turned there). With one,
/// from the side of the *geometric* surface `wo` is on: turning both
/// normals by a mapped normal that leans away from `wo` put `n_geo` below
/// the surface seen, and reflections left through it (a steep map under
/// an environment read 8 % bright). A mapped normal facing away from `wo`
/// is mirrored about the normal before the map, so the surface is never
/// black where the viewer sees it (Schüssler et al. 2017's flip, as
/// Mitsuba 3's `normalmap` does), and the map's light carries
/// [`BumpShadowing`].
pub(crate) fn shading_point(hit: &SurfaceHit, wo: Vec3, transmissive: bool) -> ShadingPoint {
    let (mut ns, mut ng) = (hit.n_shading, hit.n_geo);
    if hit.n_shading == hit.n_interp {
        if !transmissive && wo.dot(ns) < 0.0 {
            ns = -ns;
            ng = -ng;
        }
        return ShadingPoint {
            frame: Frame::from_normal(ns),
            n_geo: ng,
            bump: BumpShadowing::NONE,
        };
    }
    let mut n0 = hit.n_interp;
    if !transmissive && wo.dot(ng) < 0.0 {
        (ns, ng, n0) = (-ns, -ng, -n0);
    }
    if wo.dot(ns) * wo.dot(n0) <= 0.0 {
        ns = (2.0 * ns.dot(n0) * n0 - ns).normalize();
    }
    ShadingPoint {
        frame: Frame::from_normal(ns),
        n_geo: ng,
        bump: BumpShadowing::new(n0, ns),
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
            sp: ShadingPoint {
                frame,
                n_geo: Vec3::Z,
                bump: BumpShadowing::NONE,
            },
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

    /// A BSDF sample at this hit in world space: `wi` in world coordinates,
    /// the weight with the normal map's shadowing of `wi`
    /// ([`BumpShadowing`]), as [`Self::eval`] carries it.
    #[inline(always)]
    pub fn sample(&self, u_lobe: f32, u: glam::Vec2) -> Option<crate::material::BsdfSample> {
        let s = self.bsdf.sample(self.wo_l, u_lobe, u)?;
        let wi = self.sp.frame.to_world(s.wi);
        Some(crate::material::BsdfSample {
            wi,
            weight: s.weight * self.sp.bump.factor(wi),
            ..s
        })
    }

    /// `f(wo, wi)` for a world direction `wi` (with the normal map's
    /// shadowing of `wi`).
    pub fn eval(&self, wi: Vec3) -> crate::Rgb {
        self.bsdf.eval(self.wo_l, self.sp.frame.to_local(wi)) * self.sp.bump.factor(wi)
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

    /// A hit on the plane z = 0 whose mapped normal is tilted by `deg`
    /// towards +x.
    fn mapped_hit(deg: f32) -> SurfaceHit {
        let (sin, cos) = deg.to_radians().sin_cos();
        SurfaceHit {
            n_shading: Vec3::new(sin, 0.0, cos),
            ..SurfaceHit::placeholder()
        }
    }

    #[test]
    fn bump_shadowing_is_one_without_a_map_and_masks_grazing_light_on_a_steep_one() {
        let flat = SurfaceHit::placeholder();
        let sp = shading_point(&flat, Vec3::new(0.3, 0.2, 0.9).normalize(), false);
        assert_eq!(sp.bump, BumpShadowing::NONE);
        for wi in [Vec3::Z, Vec3::X, Vec3::new(1.0, 0.0, 1e-7).normalize()] {
            assert_eq!(sp.bump.factor(wi), 1.0, "{wi}");
        }
        let sp = shading_point(&mapped_hit(50.0), Vec3::Z, false);
        // tan² 50° / 8 = 0.178.
        assert!((sp.bump.alpha2 - 0.1775).abs() < 1e-3, "{}", sp.bump.alpha2);
        assert_eq!(sp.bump.factor(Vec3::Z), 1.0);
        let at = |deg: f32| {
            let (s, c) = deg.to_radians().sin_cos();
            sp.bump.factor(Vec3::new(s, 0.0, c))
        };
        // G = 2 / (1 + √(1 + α² tan²θ)): 0.985 at 30°, 0.67 at 80°, → 0.
        assert!((at(30.0) - 2.0 / (1.0 + (1.0f32 + 0.1775 / 3.0).sqrt())).abs() < 1e-3);
        assert!(at(30.0) > at(60.0) && at(60.0) > at(80.0) && at(89.99) < 0.02);
    }

    #[test]
    fn a_mapped_normal_facing_away_from_the_viewer_is_mirrored_about_the_surfaces_own() {
        // Tilted 60° towards +x, seen from 20° above the horizon on −x:
        // the mapped normal faces away from the viewer.
        let hit = mapped_hit(60.0);
        let wo = Vec3::new(-20f32.to_radians().cos(), 0.0, 20f32.to_radians().sin());
        assert!(wo.dot(hit.n_shading) < 0.0);
        let sp = shading_point(&hit, wo, false);
        let (s, c) = 60f32.to_radians().sin_cos();
        assert!((sp.frame.n - Vec3::new(-s, 0.0, c)).length() < 1e-5, "{}", sp.frame.n);
        assert_eq!(sp.n_geo, Vec3::Z);
        // Seen from below, the surface's other side: both normals turn.
        let below = shading_point(&hit, -Vec3::Z, false);
        assert_eq!(below.n_geo, -Vec3::Z);
        assert!((below.frame.n + hit.n_shading).length() < 1e-6);
        assert_eq!(below.bump.n0, -Vec3::Z);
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
