//! Axis-aligned bounding boxes.

use super::Placement;
use glam::Vec3;

/// Axis-aligned bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn diagonal(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// A box that holds this one placed by `p`: its eight corners placed.
    pub fn placed(&self, p: &Placement) -> Bounds {
        let mut out = Bounds::EMPTY;
        for k in 0..8 {
            let corner = Vec3::select(glam::BVec3::new(k & 1 != 0, k & 2 != 0, k & 4 != 0), self.max, self.min);
            out.grow(p.point(corner));
        }
        out
    }

    /// Radius of the bounding sphere about `center()`.
    pub fn radius(&self) -> f32 {
        0.5 * self.diagonal().length()
    }
}
