//! Drawing scene-space things over the image: photons as points and the
//! probe's radius disc, projected with the camera the user sees now (so the
//! overlay follows the mouse at display rate while the render catches up).

use photonmap::glam::{Vec2, Vec3};
use photonmap::scene::Camera;
use photonmap::{Rgb, luminance};

/// Where `p` lands in an image of `size` pixels (top-left origin) seen by
/// `camera`; `None` behind the camera or far outside the image.
pub fn project(camera: &Camera, size: Vec2, p: Vec3) -> Option<Vec2> {
    let d = camera.world_from_camera.transpose() * (p - camera.position);
    if d.z.is_nan() || d.z >= -1e-6 || !d.is_finite() {
        return None;
    }
    let tan_half = (0.5 * camera.yfov).tan();
    let aspect = size.x / size.y.max(1.0);
    let x = d.x / -d.z / (tan_half * aspect);
    let y = d.y / -d.z / tan_half;
    if x.abs() > 2.0 || y.abs() > 2.0 {
        return None;
    }
    Some(Vec2::new((x + 1.0) * 0.5 * size.x, (1.0 - y) * 0.5 * size.y))
}

/// Points on the circle of `radius` about `center` in the plane with
/// normal `n`: the gather disc.
pub fn disc_outline(center: Vec3, n: Vec3, radius: f32, segments: usize) -> Vec<Vec3> {
    let n = n.try_normalize().unwrap_or(Vec3::Z);
    let t = n.any_orthonormal_vector();
    let b = n.cross(t);
    (0..=segments)
        .map(|i| {
            let a = i as f32 / segments as f32 * std::f32::consts::TAU;
            center + (t * a.cos() + b * a.sin()) * radius
        })
        .collect()
}

/// Display colour of a photon drawn by flux: its colour at a brightness
/// normalised by `max_lum` (so the brightest photons are white-ish).
pub fn flux_colour(flux: Rgb, max_lum: f32) -> [u8; 3] {
    let l = luminance(flux);
    if l.is_nan() || l <= 0.0 || max_lum.is_nan() || max_lum <= 0.0 {
        return [40, 40, 40];
    }
    let c = flux / l * (l / max_lum).sqrt().clamp(0.15, 1.0);
    let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0) as u8;
    [q(c.x), q(c.y), q(c.z)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_inverts_the_camera_ray() {
        let cam = Camera::look_at(Vec3::new(1.0, 2.0, 5.0), Vec3::ZERO, Vec3::Y, 0.9);
        let size = Vec2::new(320.0, 200.0);
        for film in [Vec2::new(10.0, 20.0), Vec2::new(160.0, 100.0), Vec2::new(300.5, 190.25)] {
            let ray = cam.generate_ray(film, (320, 200));
            let p = ray.origin + ray.dir * 3.7;
            let back = project(&cam, size, p).expect("in front");
            assert!(back.distance(film) < 1e-2, "{back} vs {film}");
        }
        assert!(
            project(&cam, size, Vec3::new(1.0, 2.0, 6.0)).is_none(),
            "behind the camera"
        );
        assert!(project(&cam, size, Vec3::NAN).is_none());
    }

    #[test]
    fn disc_lies_in_the_plane_at_the_radius() {
        let n = Vec3::new(0.0, 1.0, 1.0);
        for p in disc_outline(Vec3::ONE, n, 0.5, 16) {
            assert!(((p - Vec3::ONE).length() - 0.5).abs() < 1e-5);
            assert!((p - Vec3::ONE).dot(n.normalize()).abs() < 1e-5);
        }
    }
}
