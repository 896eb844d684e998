//! The balanced kd-tree of Jensen's photon map, laid out in heap order.
//!
//! Built by recursive median split on the axis of largest extent; the
//! median point is stored at the node. The tree is *left-balanced* (a
//! complete binary tree), so it fills one array with no pointers and no
//! gaps: node `i` (1-based) has children `2i` and `2i+1`.
//!
//! Queries: k nearest neighbours with a bounded max-heap, pruning subtrees
//! by the current k-th distance (Jensen, "Realistic Image Synthesis Using
//! Photon Mapping", §6.3), and all points within a radius.

use super::knn_heap::{KnnHeap, Neighbor};
use rayon::prelude::*;

/// Subtrees smaller than this are built on the current thread.
const PARALLEL_BUILD_CUTOFF: usize = 1 << 14;

#[derive(Clone, Debug, Default)]
pub struct KdTree {
    /// Heap-ordered positions; index 0 is a dummy so node `i` is at `i`.
    points: Vec<[f32; 3]>,
    /// Split axis of each node (0, 1, 2); leaves hold 0.
    axes: Vec<u8>,
}

/// Size of the left subtree of a left-balanced tree with `n ≥ 1` nodes.
#[inline]
fn left_size(n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    let h = usize::BITS - 1 - n.leading_zeros(); // levels below the root
    let full = (1usize << h) - 1; // nodes in the complete levels
    let last = n - full; // nodes on the last, partial level
    let half_cap = 1usize << (h - 1); // last-level capacity of the left subtree
    (full - 1) / 2 + last.min(half_cap)
}

fn largest_axis(points: &[[f32; 3]], idx: &[u32]) -> u8 {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for &i in idx {
        let p = points[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    }
}

/// Partitions `idx` in place so its median (at `left_size(len)`) splits
/// the left subtree before it from the right subtree after it, recursively;
/// `axes[j]` gets the split axis of the subtree whose median is at `j`.
fn partition(points: &[[f32; 3]], idx: &mut [u32], axes: &mut [u8]) {
    let n = idx.len();
    if n <= 1 {
        return;
    }
    let axis = largest_axis(points, idx);
    let m = left_size(n);
    idx.select_nth_unstable_by(m, |&a, &b| {
        points[a as usize][axis as usize].total_cmp(&points[b as usize][axis as usize])
    });
    axes[m] = axis;
    let (il, ir) = idx.split_at_mut(m);
    let (al, ar) = axes.split_at_mut(m);
    let (ir, ar) = (&mut ir[1..], &mut ar[1..]);
    if n >= PARALLEL_BUILD_CUTOFF {
        rayon::join(|| partition(points, il, al), || partition(points, ir, ar));
    } else {
        partition(points, il, al);
        partition(points, ir, ar);
    }
}

/// Where heap node `h` (1-based) lives in the partitioned array of length `n`.
#[inline]
fn position_of(h: usize, n: usize) -> usize {
    let depth = usize::BITS - 1 - h.leading_zeros();
    let (mut lo, mut len) = (0usize, n);
    for bit in (0..depth).rev() {
        let ls = left_size(len);
        if (h >> bit) & 1 == 0 {
            len = ls;
        } else {
            lo += ls + 1;
            len -= ls + 1;
        }
    }
    lo + left_size(len)
}

impl KdTree {
    /// Builds the tree over `points` (in parallel on the current rayon pool).
    /// Non-finite points are skipped (they could never be found).
    ///
    /// Returns the tree and `order`: `order[node − 1]` is the input index of
    /// the point at heap node `node`. Queries report nodes; a photon map
    /// stores its photons in this order so a node indexes its photon.
    pub fn build(points: &[[f32; 3]]) -> (KdTree, Vec<u32>) {
        let mut idx: Vec<u32> = (0..points.len() as u32)
            .filter(|&i| points[i as usize].iter().all(|c| c.is_finite()))
            .collect();
        let n = idx.len();
        let mut axes_inorder = vec![0u8; n];
        partition(points, &mut idx, &mut axes_inorder);
        let (mut tree_points, mut axes, mut order) = (
            Vec::with_capacity(n + 1),
            Vec::with_capacity(n + 1),
            Vec::with_capacity(n),
        );
        tree_points.push([0.0; 3]);
        axes.push(0);
        let gathered: Vec<([f32; 3], u8, u32)> = (1..=n)
            .into_par_iter()
            .map(|h| {
                let j = position_of(h, n);
                let id = idx[j];
                (points[id as usize], axes_inorder[j], id)
            })
            .collect();
        for (p, a, id) in gathered {
            tree_points.push(p);
            axes.push(a);
            order.push(id);
        }
        (
            KdTree {
                points: tree_points,
                axes,
            },
            order,
        )
    }

    /// Number of points in the tree.
    pub fn len(&self) -> usize {
        self.points.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Position of heap node `node` (1-based).
    pub fn point(&self, node: usize) -> [f32; 3] {
        self.points[node]
    }

    /// Bytes used by the tree's arrays.
    pub fn memory_bytes(&self) -> usize {
        self.points.capacity() * 12 + self.axes.capacity()
    }

    #[inline]
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    }

    /// The `k` nearest points to `q` within `max_dist2` (squared radius),
    /// into `heap` (reset first). Neighbour indices are heap nodes (1-based).
    pub fn nearest_k(&self, q: [f32; 3], k: usize, max_dist2: f32, heap: &mut KnnHeap) {
        self.search_k(q, k, max_dist2, heap);
        heap.finish();
    }

    fn search_k(&self, q: [f32; 3], k: usize, max_dist2: f32, heap: &mut KnnHeap) {
        heap.reset(k);
        let n = self.len();
        if n == 0 || k == 0 {
            return;
        }
        let mut bound = max_dist2;
        // Stack of (node, squared distance to its region's split plane).
        let mut stack: [(u32, f32); 64] = [(0, 0.0); 64];
        let mut sp = 0usize;
        let mut node = 1usize;
        loop {
            // Descend to a leaf, pushing far children.
            while node <= n {
                let p = &self.points[node];
                let d2 = Self::dist2(p, &q);
                if d2 < bound {
                    heap.push(Neighbor {
                        dist2: d2,
                        index: node as u32,
                    });
                    if heap.is_full() {
                        bound = bound.min(heap.max_dist2());
                    }
                }
                let axis = self.axes[node] as usize;
                let delta = q[axis] - p[axis];
                let (near, far) = if delta < 0.0 {
                    (2 * node, 2 * node + 1)
                } else {
                    (2 * node + 1, 2 * node)
                };
                if far <= n && delta * delta < bound {
                    stack[sp] = (far as u32, delta * delta);
                    sp += 1;
                }
                node = near;
            }
            // Pop the next far subtree still within the bound.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (f, plane2) = stack[sp];
                if plane2 < bound {
                    node = f as usize;
                    break;
                }
            }
        }
    }

    /// All points within squared radius `r2` of `q` (unsorted), appended to `out`.
    pub fn within_radius_unsorted(&self, q: [f32; 3], r2: f32, out: &mut Vec<Neighbor>) {
        let n = self.len();
        if n == 0 {
            return;
        }
        let mut stack: [u32; 64] = [0; 64];
        let mut sp = 0usize;
        let mut node = 1usize;
        loop {
            while node <= n {
                let p = &self.points[node];
                let d2 = Self::dist2(p, &q);
                if d2 < r2 {
                    out.push(Neighbor {
                        dist2: d2,
                        index: node as u32,
                    });
                }
                let axis = self.axes[node] as usize;
                let delta = q[axis] - p[axis];
                let (near, far) = if delta < 0.0 {
                    (2 * node, 2 * node + 1)
                } else {
                    (2 * node + 1, 2 * node)
                };
                if far <= n && delta * delta < r2 {
                    stack[sp] = far as u32;
                    sp += 1;
                }
                node = near;
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn left_size_fills_a_complete_tree() {
        // n: left subtree sizes of complete binary trees.
        let want = [
            (1, 0),
            (2, 1),
            (3, 1),
            (4, 2),
            (5, 3),
            (6, 3),
            (7, 3),
            (8, 4),
            (12, 7),
            (15, 7),
        ];
        for (n, l) in want {
            assert_eq!(left_size(n), l, "n = {n}");
        }
    }

    #[test]
    fn heap_positions_are_a_permutation() {
        for n in [1usize, 2, 3, 7, 10, 100, 1023, 1024, 1025] {
            let mut seen = vec![false; n];
            for h in 1..=n {
                let p = position_of(h, n);
                assert!(!seen[p]);
                seen[p] = true;
            }
        }
    }

    #[test]
    fn children_lie_on_their_side_of_the_split() {
        let mut rng = Rng::for_key(3, 0, 0);
        let points: Vec<[f32; 3]> = (0..3000)
            .map(|_| [rng.uniform(), rng.uniform(), (rng.next_u32() % 7) as f32])
            .collect();
        let (tree, _) = KdTree::build(&points);
        for i in 2..=tree.len() {
            let parent = i / 2;
            let a = tree.axes[parent] as usize;
            if i % 2 == 0 {
                assert!(tree.points[i][a] <= tree.points[parent][a]);
            } else {
                assert!(tree.points[i][a] >= tree.points[parent][a]);
            }
        }
    }

    #[test]
    fn non_finite_points_are_skipped() {
        let (tree, order) = KdTree::build(&[[f32::NAN, 0.0, 0.0], [1.0, 1.0, 1.0], [f32::INFINITY, 0.0, 0.0]]);
        assert_eq!(tree.len(), 1);
        assert_eq!(order, vec![1]);
    }
}
