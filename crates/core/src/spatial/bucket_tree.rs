//! The kd-tree the photon maps use: the same median-split, heap-ordered
//! tree as [`super::KdTree`] (children of `i` at `2i`, `2i+1`, no
//! pointers), but splitting stops at buckets of at most [`BUCKET`] points
//! and the points are stored in leaf order, each leaf's as its x's, then
//! its y's, then its z's, side by side in one array.
//!
//! Why a second layout: with one point per node, a k-NN query visits a
//! node — a dependent load and an unpredictable branch — for every point
//! it examines. Buckets turn the last levels into a straight loop over
//! contiguous coordinates that the compiler vectorises, and a leaf's
//! coordinates share cache lines (three separate x/y/z arrays cost three
//! cache misses per leaf; a leaf is at most 192 contiguous bytes here).
//! `benches/kdtree.rs`
//! measures both against `kiddo`. `KdTree` stays as the textbook
//! reference and is tested against the same brute-force oracle.
//!
//! Node `i` at depth `d` (root `1`, depth 0) covers the points
//! `[⌊j·n/2^d⌋, ⌊(j+1)·n/2^d⌋)` with `j = i − 2^d`, so ranges need no storage.

use super::knn_heap::{KnnHeap, Neighbor};

/// Most points in a leaf.
pub const BUCKET: usize = 16;

/// Subranges smaller than this are partitioned on the current thread.
const PARALLEL_CUTOFF: usize = 1 << 15;

#[derive(Clone, Debug, Default)]
pub struct BucketKdTree {
    /// Leaf `j`, points `lo..hi`: x's at `3·lo ..`, then y's, then z's.
    coords: Vec<f32>,
    /// Points.
    n: usize,
    /// Split plane of internal node `i` (index 0 unused).
    splits: Vec<f32>,
    axes: Vec<u8>,
    /// Depth of the leaves (the tree has `2^depth` leaves).
    depth: u32,
}

#[inline]
fn range(n: usize, depth: u32, j: usize) -> (usize, usize) {
    (
        ((j as u128 * n as u128) >> depth) as usize,
        (((j as u128 + 1) * n as u128) >> depth) as usize,
    )
}

#[derive(Clone, Copy)]
struct Item {
    p: [f32; 3],
    id: u32,
}

fn largest_axis(items: &[Item]) -> usize {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for it in items {
        for a in 0..3 {
            lo[a] = lo[a].min(it.p[a]);
            hi[a] = hi[a].max(it.p[a]);
        }
    }
    let e = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    if e[0] >= e[1] && e[0] >= e[2] {
        0
    } else if e[1] >= e[2] {
        1
    } else {
        2
    }
}

/// Partitions `items` (the range of node `node` at `depth`, starting at
/// global offset `lo`) so each child's points lie on its side of the split;
/// records `(node, split, axis)` for every internal node in `out`.
fn partition(
    items: &mut [Item],
    lo: usize,
    n: usize,
    node: usize,
    depth: u32,
    leaf_depth: u32,
    out: &mut Vec<(u32, f32, u8)>,
) {
    if depth == leaf_depth {
        return;
    }
    let j = node - (1 << depth);
    let (_, mid_global) = range(n, depth + 1, 2 * j);
    let mid = mid_global - lo;
    let axis = if items.len() > 1 { largest_axis(items) } else { 0 };
    if mid > 0 && mid < items.len() {
        items.select_nth_unstable_by(mid, |a, b| a.p[axis].total_cmp(&b.p[axis]));
    }
    let split = if mid < items.len() {
        items[mid].p[axis]
    } else {
        f32::INFINITY
    };
    out.push((node as u32, split, axis as u8));
    let (left, right) = items.split_at_mut(mid);
    if left.len() + right.len() >= PARALLEL_CUTOFF {
        let mut out_right = Vec::new();
        rayon::join(
            || partition(left, lo, n, 2 * node, depth + 1, leaf_depth, out),
            || {
                partition(
                    right,
                    mid_global,
                    n,
                    2 * node + 1,
                    depth + 1,
                    leaf_depth,
                    &mut out_right,
                )
            },
        );
        out.append(&mut out_right);
    } else {
        partition(left, lo, n, 2 * node, depth + 1, leaf_depth, out);
        partition(right, mid_global, n, 2 * node + 1, depth + 1, leaf_depth, out);
    }
}

impl BucketKdTree {
    /// Builds the tree (parallel on the current rayon pool). Non-finite
    /// points are skipped. Returns the tree and `order`: `order[i]` is the
    /// input index of the point queries report as `i`.
    pub fn build(points: &[[f32; 3]]) -> (BucketKdTree, Vec<u32>) {
        let mut items: Vec<Item> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.iter().all(|c| c.is_finite()))
            .map(|(i, &p)| Item { p, id: i as u32 })
            .collect();
        let n = items.len();
        let mut depth = 0u32;
        while (n >> depth) > BUCKET {
            depth += 1;
        }
        let mut nodes = Vec::with_capacity(1usize << depth);
        partition(&mut items, 0, n, 1, 0, depth, &mut nodes);
        let mut splits = vec![(f32::INFINITY, 0u8); 1usize << depth];
        for (node, split, axis) in nodes {
            splits[node as usize] = (split, axis);
        }
        let mut coords = Vec::with_capacity(3 * n);
        for j in 0..1usize << depth {
            let (lo, hi) = range(n, depth, j);
            for a in 0..3 {
                coords.extend(items[lo..hi].iter().map(|i| i.p[a]));
            }
        }
        let tree = BucketKdTree {
            coords,
            n,
            splits: splits.iter().map(|s| s.0).collect(),
            axes: splits.iter().map(|s| s.1).collect(),
            depth,
        };
        (tree, items.iter().map(|i| i.id).collect())
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Point `i` (leaf order).
    pub fn point(&self, i: usize) -> [f32; 3] {
        assert!(i < self.n, "point {i} of {}", self.n);
        // The leaf j with lo(j) ≤ i < hi(j): ⌊i·2^d / n⌋, or the next one
        // when i is that leaf's end.
        let mut j = ((i as u128) << self.depth) as usize / self.n.max(1);
        let (mut lo, mut hi) = range(self.n, self.depth, j);
        if i >= hi {
            j += 1;
            (lo, hi) = range(self.n, self.depth, j);
        }
        let (m, off) = (hi - lo, i - lo);
        [0, 1, 2].map(|a| self.coords[3 * lo + a * m + off])
    }

    pub fn memory_bytes(&self) -> usize {
        (self.coords.capacity() + self.splits.capacity()) * 4 + self.axes.capacity()
    }

    /// Squared distances from `q` to the points of leaf `j`, into `out`.
    #[inline]
    fn leaf_dist2(&self, j: usize, q: [f32; 3], out: &mut [f32; 2 * BUCKET]) -> (usize, usize) {
        let (lo, hi) = range(self.len(), self.depth, j);
        let leaf = &self.coords[3 * lo..3 * hi];
        let (xs, rest) = leaf.split_at(hi - lo);
        let (ys, zs) = rest.split_at(hi - lo);
        for i in 0..xs.len() {
            let (dx, dy, dz) = (xs[i] - q[0], ys[i] - q[1], zs[i] - q[2]);
            out[i] = dx * dx + dy * dy + dz * dz;
        }
        (lo, hi)
    }

    /// The `k` nearest points within squared radius `max_dist2`, into `heap`
    /// (reset first). Indices are leaf-order positions (see `build`).
    pub fn nearest_k(&self, q: [f32; 3], k: usize, max_dist2: f32, heap: &mut KnnHeap) {
        self.search_k(q, k, max_dist2, heap);
        heap.finish();
    }

    /// The k-NN search: [`Self::descend`] with the heap's bound.
    fn search_k(&self, q: [f32; 3], k: usize, max_dist2: f32, heap: &mut KnnHeap) {
        heap.reset(k);
        if k == 0 {
            return;
        }
        self.descend(q, max_dist2, |d2, first, bound| heap.offer(d2, first, bound));
    }

    /// The nearest point within squared radius `max_dist2` that `accept`s
    /// (called with leaf-order indices, nearest candidates first within a
    /// leaf not guaranteed). Rejected points do not tighten the bound, so
    /// this finds what a k-NN search followed by a filter finds only when k
    /// is large enough, for the cost of one nearest-point search when most
    /// points are accepted.
    pub fn nearest_where(&self, q: [f32; 3], max_dist2: f32, accept: impl Fn(u32) -> bool) -> Option<Neighbor> {
        let mut best = None;
        self.descend(q, max_dist2, |d2, first, mut bound| {
            for (i, &d) in d2.iter().enumerate() {
                let index = first + i as u32;
                if d < bound && accept(index) {
                    bound = d;
                    best = Some(Neighbor { dist2: d, index });
                }
            }
            bound
        });
        best
    }

    /// Visits the leaves that may hold points nearer than the bound,
    /// nearest cells first: `leaf(d2, first, bound)` gets a leaf's squared
    /// distances (points `first, first + 1, …`) and returns the new bound
    /// (at most the one it got). Far subtrees are pruned by the squared
    /// distance from `q` to their cell, kept incrementally (Arya & Mount
    /// 1993): the per-axis offsets from `q` to the cell travel with each
    /// stacked subtree, and crossing a split on axis `a` changes only
    /// offset `a` (`rd' = rd − off_a² + δ²`). A split plane's distance
    /// alone is a weaker bound: in 3-D, cells diagonal to `q` pass it.
    #[inline(always)]
    fn descend(&self, q: [f32; 3], max_dist2: f32, mut leaf: impl FnMut(&[f32], u32, f32) -> f32) {
        if self.is_empty() {
            return;
        }
        let first_leaf = 1usize << self.depth;
        let mut bound = max_dist2;
        let mut stack = [(0u32, 0.0f32, [0.0f32; 3]); 64];
        let mut sp = 0;
        let (mut node, mut rd, mut off) = (1usize, 0.0f32, [0.0f32; 3]);
        let mut d2 = [0.0f32; 2 * BUCKET];
        loop {
            while node < first_leaf {
                let axis = self.axes[node] as usize;
                let delta = q[axis] - self.splits[node];
                let (near, far) = if delta < 0.0 {
                    (2 * node, 2 * node + 1)
                } else {
                    (2 * node + 1, 2 * node)
                };
                let far_rd = rd - off[axis] * off[axis] + delta * delta;
                if far_rd < bound {
                    let mut far_off = off;
                    far_off[axis] = delta;
                    stack[sp] = (far as u32, far_rd, far_off);
                    sp += 1;
                }
                node = near;
            }
            let (lo, hi) = self.leaf_dist2(node - first_leaf, q, &mut d2);
            bound = leaf(&d2[..hi - lo], lo as u32, bound);
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (f, f_rd, f_off) = stack[sp];
                if f_rd < bound {
                    (node, rd, off) = (f as usize, f_rd, f_off);
                    break;
                }
            }
        }
    }

    /// All points within squared radius `r2` of `q` (unsorted), appended to `out`.
    pub fn within_radius_unsorted(&self, q: [f32; 3], r2: f32, out: &mut Vec<Neighbor>) {
        if self.is_empty() {
            return;
        }
        let first_leaf = 1usize << self.depth;
        let mut stack = [0u32; 64];
        let mut sp = 0;
        let mut node = 1usize;
        let mut d2 = [0.0f32; 2 * BUCKET];
        loop {
            while node < first_leaf {
                let axis = self.axes[node] as usize;
                let delta = q[axis] - self.splits[node];
                let (near, far) = if delta < 0.0 {
                    (2 * node, 2 * node + 1)
                } else {
                    (2 * node + 1, 2 * node)
                };
                if delta * delta < r2 {
                    stack[sp] = far as u32;
                    sp += 1;
                }
                node = near;
            }
            let (lo, hi) = self.leaf_dist2(node - first_leaf, q, &mut d2);
            for (i, &d) in d2[..hi - lo].iter().enumerate() {
                if d < r2 {
                    out.push(Neighbor {
                        dist2: d,
                        index: (lo + i) as u32,
                    });
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }
}
