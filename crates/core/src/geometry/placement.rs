//! Where an object sits in the world: a node's affine transform, with
//! what moving its points, surface directions and normals needs.
//!
//! One place for the rule the loader applies when it copies a mesh into
//! world space and the renderer applies at an instanced mesh's hit: points
//! by the matrix, tangents by its linear part, normals by the inverse
//! transpose, and a mirroring transform (negative determinant) flips the
//! winding and the bitangent's handedness.

use glam::{Affine3A, Mat3A, Mat4, Vec3, Vec3A, Vec4};

/// An invertible affine transform from an object's space to the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    to_world: Affine3A,
    to_object: Affine3A,
    /// Inverse transpose of `to_world`'s linear part.
    normal: Mat3A,
    /// The transform mirrors: the winding order flips.
    flip: bool,
}

impl Placement {
    /// `None` when `m` is not an affine map with a finite inverse (a node
    /// scaled to zero, non-finite entries, a projective last row).
    pub fn new(m: Mat4) -> Option<Placement> {
        let affine_row = m.row(3) == Vec4::W;
        if !affine_row || !m.is_finite() {
            return None;
        }
        let to_world = Affine3A::from_mat4(m);
        let det = to_world.matrix3.determinant();
        let to_object = to_world.inverse();
        if det == 0.0 || !det.is_finite() || !to_object.is_finite() {
            return None;
        }
        Some(Placement {
            to_world,
            to_object,
            normal: to_object.matrix3.transpose(),
            flip: det < 0.0,
        })
    }

    pub fn identity() -> Placement {
        Placement::new(Mat4::IDENTITY).expect("the identity is invertible")
    }

    /// The placement moved by `shift` in world space afterwards.
    pub fn translated(&self, shift: Vec3) -> Placement {
        let m = Mat4::from_translation(shift) * Mat4::from(self.to_world);
        Placement::new(m).unwrap_or(*self)
    }

    pub fn point(&self, p: Vec3) -> Vec3 {
        self.to_world.transform_point3(p)
    }

    /// A direction along the surface (edge, tangent): the linear part.
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.to_world.transform_vector3(v)
    }

    /// A normal, unit length (zero if it collapses).
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal * Vec3A::from(n)).normalize_or_zero().into()
    }

    /// A tangent with its bitangent sign in `w`, unit length.
    pub fn tangent(&self, t: Vec4) -> Vec4 {
        self.vector(t.truncate())
            .normalize_or_zero()
            .extend(if self.flip { -t.w } else { t.w })
    }

    pub fn mirrors(&self) -> bool {
        self.flip
    }

    /// A ray's origin and direction in object space; the direction is not
    /// renormalised, so distances along the ray mean the same in both.
    pub(crate) fn ray_to_object(&self, origin: Vec3A, dir: Vec3A) -> (Vec3A, Vec3A) {
        (
            self.to_object.transform_point3a(origin),
            self.to_object.transform_vector3a(dir),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{MeshDesc, TriangleDesc};
    use glam::{Quat, Vec2};

    fn desc() -> TriangleDesc {
        TriangleDesc {
            positions: [Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: Some([Vec3::Z; 3]),
            uvs: Some([Vec2::ZERO, Vec2::X, Vec2::Y]),
            tangents: Some([Vec4::new(1.0, 0.0, 0.0, 1.0); 3]),
            material: 0,
            instance: 0,
            ..Default::default()
        }
    }

    #[test]
    fn singular_and_projective_matrices_are_refused() {
        assert!(Placement::new(Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0))).is_none());
        assert!(Placement::new(Mat4::from_cols_array(&[f32::NAN; 16])).is_none());
        let mut projective = Mat4::IDENTITY;
        projective.x_axis.w = 0.5;
        assert!(Placement::new(projective).is_none());
    }

    /// Under a non-uniform scale the normal follows the inverse transpose
    /// (it stays perpendicular to the moved surface), not the matrix.
    #[test]
    fn normals_stay_perpendicular_to_the_moved_surface() {
        let m = Mat4::from_scale_rotation_translation(Vec3::new(3.0, 0.5, 1.0), Quat::from_rotation_y(0.7), Vec3::ONE);
        let p = Placement::new(m).unwrap();
        let n = Vec3::new(1.0, 1.0, 0.0).normalize();
        let along = Vec3::new(1.0, -1.0, 0.3); // ⟂ n
        let moved = p.normal(n);
        assert!((moved.length() - 1.0).abs() < 1e-6);
        assert!(moved.dot(p.vector(along)).abs() < 1e-5);
    }

    /// A mirror keeps the front side outward: the placed triangle's
    /// winding normal agrees with its placed vertex normals.
    #[test]
    fn a_mirrored_triangle_keeps_its_front_side() {
        let p = Placement::new(Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0))).unwrap();
        assert!(p.mirrors());
        let t = MeshDesc::of_triangles(&[desc()])[0].placed(&p).triangle(0);
        let [a, b, c] = t.positions;
        let winding = (b - a).cross(c - a).normalize();
        for n in t.normals.unwrap() {
            assert!(winding.dot(n) > 0.999, "{winding} vs {n}");
        }
        assert_eq!(t.tangents.unwrap()[0].w, -1.0);
        // Same corners with the same attributes, only listed in another order.
        assert_eq!(t.positions[1], p.point(Vec3::Y));
        assert_eq!(t.uvs.unwrap()[1], Vec2::Y);
    }

    #[test]
    fn rays_keep_their_distances_in_object_space() {
        let p = Placement::new(Mat4::from_scale_rotation_translation(
            Vec3::splat(2.0),
            Quat::from_rotation_x(0.3),
            Vec3::new(5.0, 0.0, 0.0),
        ))
        .unwrap();
        let (o, d) = (Vec3A::new(1.0, 2.0, 3.0), Vec3A::new(0.0, 0.6, 0.8));
        let (lo, ld) = p.ray_to_object(o, d);
        let t = 1.7;
        let world = Vec3::from(o + t * d);
        assert!((p.point(Vec3::from(lo + t * ld)) - world).length() < 1e-5);
    }
}
