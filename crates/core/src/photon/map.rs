//! A photon map: the kd-tree over photon positions and the photons'
//! payloads stored in the tree's point order (query index `i` ↔ payload
//! `i`), so a query needs no indirection: 12 (tree) + 10 bytes a photon,
//! ≈ 200 MB for 10⁷ photons.

use super::record::{Photon, PhotonPayload};
use crate::spatial::BucketKdTree;

#[derive(Clone, Debug, Default)]
pub struct PhotonMap {
    pub tree: BucketKdTree,
    payload: Vec<PhotonPayload>,
    /// Photon paths emitted to fill this map (the flux's normaliser).
    pub emitted: u64,
}

impl PhotonMap {
    pub fn build(photons: &[Photon], emitted: u64) -> PhotonMap {
        let positions: Vec<[f32; 3]> = photons.iter().map(|p| p.position).collect();
        let (tree, order) = BucketKdTree::build(&positions);
        let payload = order.iter().map(|&i| photons[i as usize].payload).collect();
        PhotonMap { tree, payload, emitted }
    }

    pub fn len(&self) -> usize {
        self.tree.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tree.is_empty()
    }

    /// Payload of the photon a query reports as `index`.
    #[inline]
    pub fn payload(&self, index: u32) -> &PhotonPayload {
        &self.payload[index as usize]
    }

    /// Position of the photon a query reports as `index`.
    pub fn position(&self, index: u32) -> glam::Vec3 {
        glam::Vec3::from_array(self.tree.point(index as usize))
    }

    /// Bytes used by the tree and the payloads.
    pub fn memory_bytes(&self) -> usize {
        self.tree.memory_bytes() + self.payload.capacity() * std::mem::size_of::<PhotonPayload>()
    }
}
