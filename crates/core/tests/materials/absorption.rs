//! `KHR_materials_volume` attenuation: light through a glass slab of
//! thickness d comes out scaled by exp(−σd) per channel (Beer–Lambert),
//! for camera paths of every method and for photons.

use photonmap::glam::Vec3;
use photonmap::material::Material;
use photonmap::photon::{MapKind, TraceSettings, trace_photons};
use photonmap::scene::{Camera, PunctualLight, SceneDescription, TriangleDesc};
use photonmap::{Budget, Method, RenderControl, RenderSettings, Rgb, Scene};

const THICKNESS: f32 = 2.0;
const SIGMA: Rgb = Rgb::new(0.2, 0.35, 0.6);

/// Two triangles of the quad `a b c d`, wound so that their normal points
/// along `outward`.
fn quad(p: [Vec3; 4], outward: Vec3, material: u32) -> Vec<TriangleDesc> {
    let [a, b, c, d] = p;
    let flip = (b - a).cross(c - a).dot(outward) < 0.0;
    let tri = |t: [Vec3; 3]| TriangleDesc {
        positions: if flip { [t[0], t[2], t[1]] } else { t },
        material,
        instance: material,
        ..Default::default()
    };
    vec![tri([a, b, c]), tri([a, c, d])]
}

/// The closed box `lo..hi`, faces outward.
fn solid_box(lo: Vec3, hi: Vec3, material: u32) -> Vec<TriangleDesc> {
    let corner = |i: u32| Vec3::select(glam_mask(i), hi, lo);
    let mut tris = Vec::new();
    for axis in 0..3 {
        for side in [0, 1] {
            // The four corners with coordinate `axis` on `side`.
            let face: Vec<Vec3> = (0..8u32).filter(|i| (i >> axis) & 1 == side).map(corner).collect();
            // In index order the other two coordinates go 00, 10, 01, 11.
            let ring = [face[0], face[1], face[3], face[2]];
            let mut outward = Vec3::ZERO;
            outward[axis as usize] = if side == 1 { 1.0 } else { -1.0 };
            tris.extend(quad(ring, outward, material));
        }
    }
    tris
}

fn glam_mask(i: u32) -> photonmap::glam::BVec3 {
    photonmap::glam::BVec3::new(i & 1 != 0, i & 2 != 0, i & 4 != 0)
}

fn glass(absorption: Option<Rgb>) -> Material {
    Material {
        transmission: 1.0,
        metallic: 0.0,
        roughness: 0.0,
        absorption,
        ..Material::default()
    }
}

/// A slab z ∈ [−d, 0] over a white emitter at z = −3, seen from above
/// through a narrow field of view.
fn slab_over_emitter(absorption: Option<Rgb>) -> Scene {
    let mut triangles = solid_box(Vec3::new(-5.0, -5.0, -THICKNESS), Vec3::new(5.0, 5.0, 0.0), 0);
    let e = |x: f32, y: f32| Vec3::new(x, y, -3.0);
    triangles.extend(quad([e(-9., -9.), e(9., -9.), e(9., 9.), e(-9., 9.)], Vec3::Z, 1));
    Scene::build(SceneDescription {
        triangles,
        materials: vec![
            glass(absorption),
            Material {
                base_color: Rgb::ZERO,
                emission: Rgb::ONE,
                ..Material::default()
            },
        ],
        camera: Some(Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 0.05)),
        ..Default::default()
    })
}

fn mean(scene: &Scene, method: Method) -> Rgb {
    let mut s = RenderSettings::for_scene(scene, method);
    (s.width, s.height, s.budget) = (16, 12, Budget::Samples(16));
    let out = photonmap::render(scene, &s, &RenderControl::default()).unwrap();
    out.film.image().mean().as_vec3()
}

#[test]
fn a_slab_transmits_exp_minus_sigma_d_to_the_camera_with_every_method() {
    let expected = (-SIGMA * THICKNESS).map(f32::exp);
    let (clear, tinted) = (slab_over_emitter(None), slab_over_emitter(Some(SIGMA)));
    for method in [Method::PathTracer, Method::Hybrid, Method::PhotonMapper] {
        let ratio = mean(&tinted, method) / mean(&clear, method);
        // Same seed, same paths: only the light reflected twice inside
        // (Fresnel 4 % each time, weight ≈ 0.2 %) departs from exp(−σd).
        assert!(
            ((ratio - expected) / expected).abs().max_element() < 0.01,
            "{method:?}: {ratio} vs {expected}"
        );
    }
}

#[test]
fn photons_through_an_absorbing_slab_lose_exp_minus_sigma_d_of_their_flux() {
    // A dark floor under the slab, lit straight down: photons cross the
    // slab once, and few come back (albedo 0.05).
    let scene = |absorption| {
        let mut triangles = solid_box(Vec3::new(-5.0, -5.0, -THICKNESS), Vec3::new(5.0, 5.0, 0.0), 0);
        let f = |x: f32, y: f32| Vec3::new(x, y, -3.0);
        triangles.extend(quad([f(-5., -5.), f(5., -5.), f(5., 5.), f(-5., 5.)], Vec3::Z, 1));
        Scene::build(SceneDescription {
            triangles,
            materials: vec![
                glass(absorption),
                Material {
                    base_color: Rgb::splat(0.05),
                    metallic: 0.0,
                    specular: 0.0,
                    ..Material::default()
                },
            ],
            lights: vec![PunctualLight::Directional {
                direction: -Vec3::Z,
                irradiance: Rgb::ONE,
            }],
            ..Default::default()
        })
    };
    let settings = TraceSettings {
        emitted: 20_000,
        max_bounces: 8,
        seed: 3,
        glossy_threshold: 0.0,
    };
    let stored = |s: &Scene| -> Rgb {
        let out = trace_photons(s, MapKind::Global, &settings);
        assert!(out.photons.len() > 5_000, "{} photons", out.photons.len());
        out.photons.iter().map(|p| p.payload.flux()).sum()
    };
    let ratio = stored(&scene(Some(SIGMA))) / stored(&scene(None));
    let expected = (-SIGMA * THICKNESS).map(f32::exp);
    assert!(
        ((ratio - expected) / expected).abs().max_element() < 0.02,
        "{ratio} vs {expected}"
    );
}
