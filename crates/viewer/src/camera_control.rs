//! Interactive camera: orbit about a target, pan, zoom (dolly), fly, and
//! back to the scene's own camera. Plain math on the core `Camera`.

use photonmap::geometry::Bounds;
use photonmap::glam::{Vec3, vec3};
use photonmap::scene::Camera;

/// An orbit camera: looks at `target` from `distance` along the direction
/// given by `yaw` (about +Y) and `pitch` (up from the horizon), Y up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    pub target: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
    pub yfov: f32,
    /// Scene size, which sets pan and fly speeds.
    pub scene_radius: f32,
}

/// Pitch stays short of straight up or down, where yaw is undefined.
const MAX_PITCH: f32 = 1.55;

impl OrbitCamera {
    /// The orbit camera that reproduces `cam` (up to roll), orbiting about
    /// the point in front of it nearest the scene's centre.
    pub fn from_camera(cam: &Camera, bounds: &Bounds) -> OrbitCamera {
        let radius = if bounds.is_empty() {
            1.0
        } else {
            bounds.radius().max(1e-6)
        };
        let fwd = cam.forward();
        let center = if bounds.is_empty() {
            cam.position + fwd
        } else {
            bounds.center()
        };
        let distance = (center - cam.position).dot(fwd).max(radius * 0.05);
        let pitch = fwd.y.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
        let yaw = (-fwd.x).atan2(-fwd.z);
        OrbitCamera {
            target: cam.position + fwd * distance,
            yaw,
            pitch: -pitch,
            distance,
            yfov: cam.yfov,
            scene_radius: radius,
        }
    }

    /// Unit vector from the target to the eye.
    fn eye_dir(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        vec3(cp * sy, sp, cp * cy)
    }

    pub fn camera(&self) -> Camera {
        let eye = self.target + self.eye_dir() * self.distance;
        Camera::look_at(eye, self.target, Vec3::Y, self.yfov)
    }

    /// Orbit by screen-space drag, in radians.
    pub fn orbit(&mut self, dyaw: f32, dpitch: f32) {
        if dyaw.is_finite() && dpitch.is_finite() {
            self.yaw = (self.yaw + dyaw).rem_euclid(std::f32::consts::TAU);
            self.pitch = (self.pitch + dpitch).clamp(-MAX_PITCH, MAX_PITCH);
        }
    }

    /// Moves the target in the image plane by a fraction of the view height.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        if !(dx.is_finite() && dy.is_finite()) {
            return;
        }
        let cam = self.camera();
        let right = cam.world_from_camera.x_axis;
        let up = cam.world_from_camera.y_axis;
        let h = 2.0 * self.distance * (0.5 * self.yfov).tan();
        self.target += (-right * dx + up * dy) * h;
    }

    /// Dolly towards the target: `factor` < 1 comes closer.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            let min = self.scene_radius * 1e-4;
            let max = self.scene_radius * 1e3;
            self.distance = (self.distance * factor).clamp(min, max);
        }
    }

    /// Fly: moves eye and target together along the view (`forward`), the
    /// image's right and world up, in scene radii.
    pub fn fly(&mut self, forward: f32, right: f32, up: f32) {
        let cam = self.camera();
        let d = cam.forward() * forward + cam.world_from_camera.x_axis * right + Vec3::Y * up;
        if d.is_finite() {
            self.target += d * self.scene_radius;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> Bounds {
        let mut b = Bounds::EMPTY;
        b.grow(vec3(-1.0, -1.0, -1.0));
        b.grow(vec3(1.0, 1.0, 1.0));
        b
    }

    #[test]
    fn reproduces_a_camera_without_roll() {
        for (eye, at) in [
            (vec3(0.0, 0.0, 5.0), Vec3::ZERO),
            (vec3(3.0, 2.0, -4.0), vec3(0.2, 0.1, 0.0)),
            (vec3(-2.0, -3.0, 1.0), Vec3::ZERO),
        ] {
            let cam = Camera::look_at(eye, at, Vec3::Y, 0.8);
            let o = OrbitCamera::from_camera(&cam, &bounds());
            let back = o.camera();
            assert!(back.position.distance(cam.position) < 1e-4, "{back:?} vs {cam:?}");
            assert!(back.forward().dot(cam.forward()) > 0.99999);
            assert_eq!(back.yfov, cam.yfov);
        }
    }

    #[test]
    fn orbit_keeps_distance_pan_keeps_direction_zoom_scales() {
        let cam = Camera::look_at(vec3(0.0, 1.0, 5.0), Vec3::ZERO, Vec3::Y, 0.8);
        let mut o = OrbitCamera::from_camera(&cam, &bounds());
        let d = o.distance;
        o.orbit(0.7, 0.3);
        assert!((o.camera().position.distance(o.target) - d).abs() < 1e-4);
        o.orbit(0.0, 100.0);
        assert!(o.pitch <= MAX_PITCH && o.camera().position.is_finite());
        let f = o.camera().forward();
        o.pan(0.1, -0.2);
        assert!(o.camera().forward().dot(f) > 0.99999);
        o.zoom(0.5);
        assert!((o.distance - d * 0.5).abs() < 1e-4);
        o.zoom(f32::NAN);
        o.orbit(f32::INFINITY, 0.0);
        o.fly(f32::NAN, 0.0, 0.0);
        assert!(o.camera().position.is_finite());
    }
}
