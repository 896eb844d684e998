//! Pinhole perspective camera, glTF convention: looks down local −Z, +Y up,
//! +X to the image right; pixel (0, 0) is the top-left one.

use crate::geometry::Bounds;
use crate::geometry::{Cone, Ray};
use glam::{Mat3, Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    /// Columns: camera right, up, backward (−forward), all unit length.
    pub world_from_camera: Mat3,
    /// Vertical field of view in radians.
    pub yfov: f32,
}

impl Camera {
    /// From a node's world matrix columns (scale is removed).
    pub fn from_world_matrix(m: glam::Mat4, yfov: f32) -> Camera {
        let (_, rotation, translation) = m.to_scale_rotation_translation();
        let rotation = if rotation.is_finite() {
            rotation.normalize()
        } else {
            glam::Quat::IDENTITY
        };
        Camera {
            position: if translation.is_finite() {
                translation
            } else {
                Vec3::ZERO
            },
            world_from_camera: Mat3::from_quat(rotation),
            yfov: sanitize_fov(yfov),
        }
    }

    /// A camera at `position` looking at `target`.
    pub fn look_at(position: Vec3, target: Vec3, up: Vec3, yfov: f32) -> Camera {
        let back = (position - target).try_normalize().unwrap_or(Vec3::Z);
        let right = up
            .cross(back)
            .try_normalize()
            .unwrap_or_else(|| back.any_orthonormal_vector());
        let up = back.cross(right);
        Camera {
            position,
            world_from_camera: Mat3::from_cols(right, up, back),
            yfov: sanitize_fov(yfov),
        }
    }

    /// Where the default camera looks from, seen from the bounds' centre: a
    /// three-quarter view of a glTF model's front (+Z), 30° to its right and
    /// 20° above, as glTF viewers frame a model. Never along an axis, so a
    /// plane in any axis plane is seen face on enough (head-on along −Z
    /// saw a plane in the XZ plane edge-on: nothing).
    pub const FRAMING_DIRECTION: Vec3 = Vec3::new(0.469_846_3, 0.342_020_1, 0.813_797_7);

    /// Default when a file has no camera: looking at the bounds' centre
    /// along [`Self::FRAMING_DIRECTION`] from far enough that the bounding
    /// sphere fits a 40° view.
    pub fn framing(bounds: &Bounds) -> Camera {
        let yfov = 40f32.to_radians();
        if bounds.is_empty() {
            return Camera::look_at(Self::FRAMING_DIRECTION * 5.0, Vec3::ZERO, Vec3::Y, yfov);
        }
        let c = bounds.center();
        let r = bounds.radius().max(1e-6);
        let dist = r / (0.5 * yfov).sin() * 1.05;
        Camera::look_at(c + Self::FRAMING_DIRECTION * dist, c, Vec3::Y, yfov)
    }

    pub fn forward(&self) -> Vec3 {
        -self.world_from_camera.z_axis
    }

    /// Primary ray through film position `film` (pixels, `(0,0)` top-left
    /// corner of the image, `(w,h)` bottom-right) for an image of `size`.
    pub fn generate_ray(&self, film: Vec2, size: (u32, u32)) -> Ray {
        let (w, h) = (size.0.max(1) as f32, size.1.max(1) as f32);
        let tan_half = (0.5 * self.yfov).tan();
        let aspect = w / h;
        let x = (2.0 * film.x / w - 1.0) * tan_half * aspect;
        let y = (1.0 - 2.0 * film.y / h) * tan_half;
        let dir = (self.world_from_camera * Vec3::new(x, y, -1.0)).normalize();
        // A pixel's angle at the image centre.
        let cone = Cone {
            width: 0.0,
            spread: 2.0 * tan_half / h,
        };
        Ray {
            cone,
            ..Ray::new(self.position, dir)
        }
    }
}

fn sanitize_fov(yfov: f32) -> f32 {
    if yfov.is_finite() && yfov > 1e-4 && yfov < std::f32::consts::PI - 1e-3 {
        yfov
    } else {
        40f32.to_radians()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default camera sees a model's bounding sphere whole, and a
    /// plane through its centre in any axis plane at ≥ 20° (none edge-on).
    #[test]
    fn the_default_camera_frames_the_bounds_and_sees_every_axis_plane() {
        let bounds = Bounds {
            min: Vec3::new(-1.0, 2.0, -3.0),
            max: Vec3::new(3.0, 2.5, 1.0),
        };
        let c = Camera::framing(&bounds);
        let to_centre = bounds.center() - c.position;
        assert!((c.forward() - to_centre.normalize()).length() < 1e-5);
        let sphere_half_angle = (bounds.radius() / to_centre.length()).asin();
        assert!(
            sphere_half_angle <= 0.5 * c.yfov,
            "{sphere_half_angle} > {}",
            0.5 * c.yfov
        );
        for n in [Vec3::X, Vec3::Y, Vec3::Z] {
            assert!(c.forward().dot(n).abs() >= 20f32.to_radians().sin() - 1e-6, "{n}");
        }
        assert!((Camera::FRAMING_DIRECTION.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn centre_ray_is_forward_and_corners_match_fov() {
        let c = Camera::look_at(Vec3::new(0.0, 1.0, 4.0), Vec3::new(0.0, 1.0, 0.0), Vec3::Y, 0.6);
        let r = c.generate_ray(Vec2::new(160.0, 120.0), (320, 240));
        assert!((r.dir - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
        let top = c.generate_ray(Vec2::new(160.0, 0.0), (320, 240));
        assert!((top.dir.y.atan2(-top.dir.z) - 0.3).abs() < 1e-5);
        let right = c.generate_ray(Vec2::new(320.0, 120.0), (320, 240));
        assert!(right.dir.x > 0.0);
    }
}
