//! Surface interaction: a ray's hit as [`SurfaceHit`] (position, normals,
//! barycentrics, material, the arriving ray's cone), alpha coverage, and
//! what a hit reads from the scene (materials, textures, BSDFs, emission).

use super::{LightSample, Scene, TriangleShading, perturbed_normal};
use crate::Rgb;
use crate::accel::{Hit, NO_INSTANCE, Triangle};
use crate::codec::encode_direction;
use crate::geometry::Cone;
use crate::material::{AlphaMode, Bsdf, Material, ShadingParams, TextureRef};
use glam::{Vec2, Vec3, Vec4};

/// A ray–surface intersection with everything shading needs.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub p: Vec3,
    pub t: f32,
    /// Unit geometric normal, on the triangle's front side (winding order).
    pub n_geo: Vec3,
    /// Unit shading normal on the same side as `n_geo`.
    pub n_shading: Vec3,
    /// The interpolated vertex normal before the material's normal map:
    /// `n_shading` itself (bit for bit) where there is no map.
    pub n_interp: Vec3,
    /// Barycentrics `(b1, b2)` of the hit on its triangle (for the other
    /// vertex attributes: second UV set, colours, tangents).
    pub bary: Vec2,
    pub material: u32,
    pub prim: u32,
    /// The placed copy of a shared mesh the hit is on ([`Accel::placement`](crate::accel::Accel::placement)),
    /// or [`NO_INSTANCE`].
    pub instance: u32,
    /// Light index when the triangle is emissive.
    pub light: Option<u32>,
    /// Largest vertex coordinate magnitude of the triangle: the scale of
    /// the hit's rounding error, for ray offsets.
    pub offset_scale: f32,
    /// The arriving ray's cone here (its width at the hit), passed on by
    /// mirrors and glass; zero for rays without one.
    pub cone: Cone,
    /// `(footprint / |cos θ|)² / (2 · triangle area)`: with the texture's
    /// texel area of the triangle, the lookup's mipmap level (0: none).
    pub lod_scale: f32,
}

impl SurfaceHit {
    /// A hit at the origin facing +z, finite throughout: what the path
    /// tracer's idle lanes hold (`ShadedHit::placeholder`).
    pub fn placeholder() -> SurfaceHit {
        SurfaceHit {
            p: Vec3::ZERO,
            t: 0.0,
            n_geo: Vec3::Z,
            n_shading: Vec3::Z,
            n_interp: Vec3::Z,
            bary: Vec2::ZERO,
            material: 0,
            prim: 0,
            instance: 0,
            light: None,
            offset_scale: 0.0,
            cone: Cone::default(),
            lod_scale: 0.0,
        }
    }
}

/// How the ray that found a hit arrived: [`SurfaceHit`]'s `t`, `cone`
/// and `lod_scale`, known before the hit is built so it is built once.
#[derive(Clone, Copy, Default)]
struct Arrival {
    t: f32,
    cone: Cone,
    lod_scale: f32,
}

/// See [`SurfaceHit::offset_scale`].
pub(super) fn offset_scale(tri: &Triangle) -> f32 {
    tri.vertices().iter().fold(0.0f32, |m, v| m.max(v.abs().max_element()))
}

/// A vertex attribute at barycentrics `(b1, b2)`.
pub(super) fn interpolate<T>(corners: &[T; 3], bary: Vec2) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    corners[0] * (1.0 - bary.x - bary.y) + corners[1] * bary.x + corners[2] * bary.y
}

/// Most back faces in a row a camera ray passes through
/// ([`Scene::camera_hit`]).
const MAX_CULLED_LAYERS: usize = 64;

impl Scene {
    /// Closest hit along `ray`, with shading data.
    pub fn intersect(&self, ray: &crate::geometry::Ray) -> Option<SurfaceHit> {
        self.closest(ray)
    }

    /// [`Self::intersect`] written into `out` (left as it was on a miss):
    /// false when nothing is hit. For a caller that keeps the hit in a
    /// larger record (the path tracer's lanes): a returned `SurfaceHit`,
    /// written field by field, was copied out with 32-byte loads that
    /// could not be forwarded from those stores (8 % of the path tracer's
    /// own samples on sds, `perf annotate`).
    pub fn intersect_into(&self, ray: &crate::geometry::Ray, out: &mut SurfaceHit) -> bool {
        match self.closest(ray) {
            Some(hit) => {
                *out = hit;
                true
            }
            None => false,
        }
    }

    /// [`Self::intersect_into`] for a ray from the camera: the back face of
    /// a single-sided material is not seen, as glTF viewers cull it (a
    /// plane seen from behind, the inside of an open model); the ray goes
    /// on behind it, `ray` left starting there. Every other ray sees both
    /// sides of every surface, so light is transported as before.
    pub fn camera_hit(&self, ray: &mut crate::geometry::Ray, out: &mut SurfaceHit) -> bool {
        for _ in 0..MAX_CULLED_LAYERS {
            if !self.intersect_into(ray, out) {
                return false;
            }
            if !(self.culls_back_faces && ray.dir.dot(out.n_geo) > 0.0 && self.material(out).culls_back_faces()) {
                return true;
            }
            ray.origin = super::shading::spawn_origin(out.p, out.n_geo, ray.dir, out.offset_scale);
            ray.cone.width = ray.cone.width_at(out.t);
            ray.t_max -= out.t;
        }
        false
    }

    /// [`Self::camera_hit`] returning the hit, as [`Self::intersect`] does.
    pub fn camera_intersect(&self, ray: &mut crate::geometry::Ray) -> Option<SurfaceHit> {
        let mut hit = SurfaceHit::placeholder();
        self.camera_hit(ray, &mut hit).then_some(hit)
    }

    /// The body of [`Self::intersect`] and [`Self::intersect_into`],
    /// inlined into each: `inline(always)` on `intersect` itself made the
    /// PGO build slower (1.048×, docs/performance.md "Known not to pay").
    #[inline(always)]
    fn closest(&self, ray: &crate::geometry::Ray) -> Option<SurfaceHit> {
        let hit = if self.alpha_tested {
            self.accel
                .intersect_where(ray, |slot, b1, b2| self.present(slot, b1, b2))?
        } else {
            // The first hit found is usually the nearest (traversal is
            // nearest first): fetch its shading data while traversal
            // finishes.
            self.accel.intersect_where(ray, |slot, _, _| {
                crate::accel::prefetch(&self.shading[slot as usize], std::mem::size_of::<TriangleShading>());
                true
            })?
        };
        Some(self.surface(ray, hit))
    }

    /// True when the segment from `origin` along `dir` (unnormalised ok) to
    /// `t_max` is blocked.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        if self.alpha_tested {
            self.accel
                .occluded_where(origin, dir, t_max, |slot, b1, b2| self.present(slot, b1, b2))
        } else {
            self.accel.occluded(origin, dir, t_max)
        }
    }

    /// Beer–Lambert transmittance `exp(−σ·d)` of the segment `ray`
    /// travelled to `hit` when it ran inside an absorbing glass solid
    /// (`KHR_materials_volume`): `hit` is then on the solid's back face
    /// (a closed mesh with outward normals, as glTF requires). `None` for
    /// every other segment, and at once in a scene without absorption.
    /// Every tracer applies it after its intersection (camera, gather and
    /// photon paths), so coloured glass tints what is seen through it and
    /// the caustics it casts.
    pub fn volume_transmittance(&self, ray: &crate::geometry::Ray, hit: &SurfaceHit) -> Option<Rgb> {
        if !self.absorbing {
            return None;
        }
        let sigma = self.material(hit).absorption?;
        if ray.dir.dot(hit.n_geo) <= 0.0 {
            return None;
        }
        let distance = hit.t * ray.dir.length();
        Some((-sigma * distance).map(f32::exp))
    }

    /// Whether a ray query finds the surface of BVH slot `slot` at
    /// barycentrics `(b1, b2)`: every query goes through here (camera,
    /// shadow, gather and photon rays), so all see the same alpha mask.
    /// Blending draws its coin from a hash of the hit, so each query of one
    /// point decides alike and the result does not depend on threads.
    fn present(&self, slot: u32, b1: f32, b2: f32) -> bool {
        let s = &self.shading[slot as usize];
        let m = &self.materials[s.material as usize];
        if !m.is_alpha_tested() {
            return true;
        }
        let bary = Vec2::new(b1, b2);
        // Coverage at full resolution: a mipmapped mask's averaged alpha
        // would erode (or grow) the cut-out at a distance.
        let texture_alpha = self
            .lookup_at(m.base_color_texture, slot, bary, true, 0.0)
            .map_or(1.0, |c| c.w);
        let alpha = m.alpha * texture_alpha * self.vertex_color(slot, bary).w;
        match m.alpha_mode {
            AlphaMode::Opaque => true,
            AlphaMode::Mask { cutoff } => alpha >= cutoff,
            AlphaMode::Blend => {
                let key = ((slot as u64) << 32 | b1.to_bits() as u64) ^ crate::rng::mix64(b2.to_bits() as u64);
                let u = (crate::rng::mix64(key) >> 40) as f32 / (1u64 << 24) as f32;
                u < alpha
            }
        }
    }

    fn surface(&self, ray: &crate::geometry::Ray, hit: Hit) -> SurfaceHit {
        let tri = self.accel.hit_triangle(&hit);
        let arrival = self.arrival(ray, &tri, hit.t);
        self.surface_on(&tri, hit.instance, hit.prim, hit.b1, hit.b2, arrival)
    }

    /// `ray` arriving at distance `t` on `tri`: its cone there and the
    /// texture footprint it gives (only texture lookups read them).
    fn arrival(&self, ray: &crate::geometry::Ray, tri: &Triangle, t: f32) -> Arrival {
        if ray.cone == Cone::default() || self.textures.is_empty() {
            return Arrival {
                t,
                ..Arrival::default()
            };
        }
        let width = ray.cone.width_at(t);
        // |cos| to the geometric normal: its side (a mirroring placement
        // turns it) does not matter.
        let cos = (tri.normal().dot(ray.dir) / ray.dir.length()).abs().max(1e-2);
        let footprint = width / cos;
        let lod_scale = footprint * footprint / (2.0 * tri.area());
        Arrival {
            t,
            cone: Cone {
                width,
                spread: ray.cone.spread,
            },
            lod_scale: if lod_scale.is_finite() { lod_scale } else { 0.0 },
        }
    }

    /// Shading data at barycentrics `(b1, b2)` on triangle `prim` of the
    /// world's own triangles (a point sampled on a light).
    pub fn surface_at(&self, prim: u32, b1: f32, b2: f32) -> SurfaceHit {
        self.surface_on(
            &self.accel.triangle(prim),
            NO_INSTANCE,
            prim,
            b1,
            b2,
            Arrival::default(),
        )
    }

    /// [`Self::surface_at`] on `tri` (world space), triangle `prim` of
    /// placed copy `instance`: the slot's stored normals are in its
    /// mesh's space, placed here.
    fn surface_on(&self, tri: &Triangle, instance: u32, prim: u32, b1: f32, b2: f32, arrival: Arrival) -> SurfaceHit {
        let s = &self.shading[prim as usize];
        let b0 = 1.0 - b1 - b2;
        let mut n_interp = b0 * s.normals[0] + b1 * s.normals[1] + b2 * s.normals[2];
        let (n_geo, offset_scale) = match self.accel.placement(instance) {
            None => (s.n_geo, s.offset_scale),
            Some(p) => {
                // The stored winding is the mesh's: a mirror turns it inward.
                let n_geo = if p.mirrors() { -tri.normal() } else { tri.normal() };
                n_interp = p.normal(n_interp);
                if n_interp.dot(n_geo) < 0.0 {
                    n_interp = -n_interp;
                }
                (n_geo, offset_scale(tri))
            }
        };
        let n_interp = n_interp.try_normalize().unwrap_or(n_geo);
        let bary = Vec2::new(b1, b2);
        // Built once, in place: a hit assembled and then patched (its
        // normal mapped through a reference to it) was copied out through
        // the stack, and reading the copy back stalled on store forwarding
        // (≈ 2 % of the path tracer's time on sds).
        SurfaceHit {
            p: tri.point(b1, b2),
            t: arrival.t,
            n_geo,
            n_shading: self.mapped_normal(s.material, prim, instance, bary, n_interp, n_geo),
            n_interp,
            bary,
            material: s.material,
            prim,
            instance,
            light: (s.light != u32::MAX).then_some(s.light),
            offset_scale,
            cone: arrival.cone,
            lod_scale: arrival.lod_scale,
        }
    }

    /// The shading normal `n_interp` after material `material`'s normal
    /// map, if any, at barycentrics `bary` of slot `prim` in placed copy
    /// `instance`.
    fn mapped_normal(&self, material: u32, prim: u32, instance: u32, bary: Vec2, n_interp: Vec3, n_geo: Vec3) -> Vec3 {
        let m = &self.materials[material as usize];
        let (Some(map), Some(t)) = (m.normal_texture, self.corners(&self.tangents, prim)) else {
            return n_interp;
        };
        // Data, not colour: read at full resolution (see `lookup`).
        let Some(texel) = self.lookup_at(Some(map), prim, bary, false, 0.0) else {
            return n_interp;
        };
        let mut tangent = interpolate(&t, bary);
        if let Some(p) = self.accel.placement(instance) {
            tangent = p.tangent(tangent);
        }
        let mapped = perturbed_normal(n_interp, tangent, texel.truncate(), m.normal_scale);
        // A map tilting past the geometric horizon would shade the back of
        // the surface: keep the interpolated normal there.
        if mapped.dot(n_geo) > 0.0 { mapped } else { n_interp }
    }

    /// The unit geometric normal of slot `prim` as stored at load: in its
    /// mesh's space, which for the world's own triangles is world space —
    /// every light's: `Scene::build` flattens emissive shared meshes.
    pub fn geometric_normal(&self, prim: u32) -> Vec3 {
        self.shading[prim as usize].n_geo
    }

    /// `encode_direction(n)` for a normal `n` at `hit`: read from the
    /// hit's shading record when `n` is its slot's geometric normal or
    /// that turned over (an unplaced hit's `n_geo` is the slot's own, bit
    /// for bit), encoded otherwise. The same bytes either way.
    pub fn encoded_normal(&self, hit: &SurfaceHit, n: Vec3) -> [u8; 2] {
        if hit.instance == NO_INSTANCE {
            let s = &self.shading[hit.prim as usize];
            if n == s.n_geo {
                return s.normal_codes[0];
            }
            if n == -s.n_geo {
                return s.normal_codes[1];
            }
        }
        encode_direction(n)
    }

    pub fn material(&self, hit: &SurfaceHit) -> &Material {
        &self.materials[hit.material as usize]
    }

    /// Texture `tex` at the hit, in its UV set, after its transform.
    /// Colour (`srgb`: base colour, emission) is read at the mipmap level
    /// of the hit's footprint: it enters the pixel linearly, so its
    /// average over the footprint is what the pixel's samples would
    /// average to. Data (normal, metallic-roughness maps) is read at full
    /// resolution: shading is not linear in it — an averaged normal map
    /// shades flat and bright (4 % too bright on the scale scene against
    /// the supersampled image; Toksvig or LEAN mapping would be needed).
    fn lookup(&self, tex: Option<TextureRef>, hit: &SurfaceHit, srgb: bool) -> Option<glam::Vec4> {
        let lod_scale = if srgb { hit.lod_scale } else { 0.0 };
        self.lookup_at(tex, hit.prim, hit.bary, srgb, lod_scale)
    }

    /// [`Self::lookup`] at barycentrics `bary` of triangle `prim`, with
    /// [`SurfaceHit::lod_scale`] `lod_scale` (0: full resolution).
    fn lookup_at(
        &self,
        tex: Option<TextureRef>,
        prim: u32,
        bary: Vec2,
        srgb: bool,
        lod_scale: f32,
    ) -> Option<glam::Vec4> {
        let t = tex?;
        let corners = match (t.tex_coord, self.corners(&self.uvs1, prim)) {
            (1, Some(uv1)) => uv1,
            _ => self.uv0_corners(prim),
        };
        let uv = t.transform.apply(interpolate(&corners, bary));
        let tx = self.textures.get(t.texture)?;
        if lod_scale == 0.0 {
            return Some(tx.sample(uv, srgb));
        }
        // The level whose texels are the footprint's size: log2 of the
        // footprint in texels, √(footprint² · texel area / world area).
        let [a, b, c] = corners;
        let uv_area2 = (b - a).perp_dot(c - a).abs() * t.transform.area_scale();
        let texels2 = uv_area2 * tx.width as f32 * tx.height as f32;
        let lod = 0.5 * (lod_scale * texels2).log2();
        Some(tx.sample_lod(uv, lod, srgb))
    }

    /// The hit's texture coordinates in its first UV set (`TEXCOORD_0`;
    /// zero where the mesh has none), before any texture transform.
    pub fn uv(&self, hit: &SurfaceHit) -> Vec2 {
        interpolate(&self.uv0_corners(hit.prim), hit.bary)
    }

    /// Slot `prim`'s corner coordinates in the first UV set (zero where
    /// no mesh has one): what texture lookups and [`Self::uv`] read.
    fn uv0_corners(&self, prim: u32) -> [Vec2; 3] {
        self.corners(&self.uvs0, prim).unwrap_or([Vec2::ZERO; 3])
    }

    /// Vertex table `table` at slot `prim`'s corners; `None` when the
    /// scene has no such attribute (an empty table).
    #[inline]
    fn corners<T: Copy>(&self, table: &[T], prim: u32) -> Option<[T; 3]> {
        // Written out: `[T; 3]::map` was left a call (5 % of the path
        // tracer's time on cornell-glass).
        if table.is_empty() {
            return None;
        }
        let [a, b, c] = self.slot_vertices[prim as usize];
        Some([table[a as usize], table[b as usize], table[c as usize]])
    }

    /// `COLOR_0` at the hit (white without vertex colours).
    fn vertex_color(&self, prim: u32, bary: Vec2) -> Vec4 {
        self.corners(&self.colors, prim)
            .map_or(Vec4::ONE, |c| interpolate(&c, bary))
    }

    /// The BSDF at a hit, with textures applied.
    pub fn bsdf(&self, hit: &SurfaceHit) -> Bsdf {
        if let Some(b) = self.fixed_bsdfs[hit.material as usize] {
            return b;
        }
        let m = self.material(hit);
        let mut params = ShadingParams::of(m);
        params.base_color = self.base_color(m, hit);
        if let Some(mr) = self.lookup(m.metallic_roughness_texture, hit, false) {
            params.roughness *= mr.y;
            params.metallic *= mr.z;
        }
        if let Some(c) = self.lookup(m.specular_color_texture, hit, true) {
            params.specular_color *= c.truncate();
        }
        m.bsdf(params)
    }

    /// Samples incident light at `p` (next-event estimation): the light
    /// sampler's sample, with a textured emitter's radiance read at the
    /// sampled point, as an emitter hit there reads it. `None` when
    /// nothing arrives (a black texel included).
    pub fn sample_li(&self, p: Vec3, u_light: f32, u: Vec2) -> Option<LightSample> {
        let emission = |prim, le, textured, b| self.triangle_light_emission(prim, le, textured, b);
        self.light_sampler.sample_li(&self.lights, p, (u_light, u), emission)
    }

    /// Radiance a triangle light emits from its front face at barycentrics
    /// `b` of its slot `prim`, given its [`Light::Triangle`] fields: the
    /// factor `le`, times the texel where the light is `textured`. Only a
    /// texture needs the point's surface attributes: light samples and
    /// photon emission (once per photon path) skip building a
    /// [`SurfaceHit`] otherwise.
    pub(crate) fn triangle_light_emission(&self, prim: u32, le: Rgb, textured: bool, b: Vec2) -> Rgb {
        if textured {
            self.emitted(&self.surface_at(prim, b.x, b.y), self.geometric_normal(prim))
        } else {
            le
        }
    }

    /// What an unlit surface (`KHR_materials_unlit`) at `hit` shows camera
    /// paths: its base colour, times its texture and vertex colour; `None`
    /// for every other surface.
    #[inline]
    pub fn unlit(&self, hit: &SurfaceHit) -> Option<Rgb> {
        if !self.has_unlit {
            return None;
        }
        let m = self.material(hit);
        m.unlit.then(|| self.base_color(m, hit))
    }

    /// Material `m`'s base colour at `hit`: its factor times the vertex
    /// colour and the base colour texture.
    fn base_color(&self, m: &Material, hit: &SurfaceHit) -> Rgb {
        let mut c = m.base_color * self.vertex_color(hit.prim, hit.bary).truncate();
        if let Some(t) = self.lookup(m.base_color_texture, hit, true) {
            c *= t.truncate();
        }
        c
    }

    /// Radiance emitted from a hit towards `wo` (front face only).
    pub fn emitted(&self, hit: &SurfaceHit, wo: Vec3) -> Rgb {
        let m = self.material(hit);
        if !m.is_emissive() || wo.dot(hit.n_geo) <= 0.0 {
            return Rgb::ZERO;
        }
        match self.lookup(m.emissive_texture, hit, true) {
            Some(c) => m.emission * c.truncate(),
            None => m.emission,
        }
    }
}
