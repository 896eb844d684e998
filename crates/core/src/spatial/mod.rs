//! Spatial search over photons: our balanced kd-tree and its k-NN heap.

mod kd_tree;
mod knn_heap;

pub use kd_tree::KdTree;
pub use knn_heap::{KnnHeap, Neighbor};
