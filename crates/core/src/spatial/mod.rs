//! Spatial search over photons.
//!
//! [`KdTree`] is Jensen's balanced kd-tree, one point per node in heap
//! order: the reference. [`BucketKdTree`] is the same heap-ordered median
//! tree with leaf buckets and coordinates in separate arrays: what the
//! photon maps use, because it is faster (see `benches/kdtree.rs` and
//! `docs/benchmarks.md`). Both are tested against brute force.

mod bucket_tree;
mod kd_tree;
mod knn_heap;

pub use bucket_tree::{BUCKET, BucketKdTree};
pub use kd_tree::KdTree;
pub use knn_heap::{KnnHeap, Neighbor};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    }

    fn brute(points: &[[f32; 3]], q: [f32; 3], k: usize, r2: f32) -> Vec<f32> {
        let mut d: Vec<f32> = points.iter().map(|&p| dist2(p, q)).filter(|&d| d < r2).collect();
        d.sort_by(f32::total_cmp);
        d.truncate(k);
        d
    }

    /// What the oracle tests need from a tree: both trees report neighbours
    /// by their own index (heap node for `KdTree`, leaf order for `BucketKdTree`).
    trait Searchable: Sized {
        fn build(points: &[[f32; 3]]) -> (Self, Vec<u32>);
        fn len(&self) -> usize;
        /// Position of the point reported as `index`, and its slot in `order`.
        fn reported(&self, index: u32) -> ([f32; 3], usize);
        fn knn(&self, q: [f32; 3], k: usize, r2: f32, heap: &mut KnnHeap);
        fn range(&self, q: [f32; 3], r2: f32, out: &mut Vec<Neighbor>);
    }

    impl Searchable for KdTree {
        fn build(points: &[[f32; 3]]) -> (Self, Vec<u32>) {
            KdTree::build(points)
        }
        fn len(&self) -> usize {
            KdTree::len(self)
        }
        fn reported(&self, index: u32) -> ([f32; 3], usize) {
            (self.point(index as usize), index as usize - 1)
        }
        fn knn(&self, q: [f32; 3], k: usize, r2: f32, heap: &mut KnnHeap) {
            self.nearest_k(q, k, r2, heap)
        }
        fn range(&self, q: [f32; 3], r2: f32, out: &mut Vec<Neighbor>) {
            self.within_radius_unsorted(q, r2, out)
        }
    }

    impl Searchable for BucketKdTree {
        fn build(points: &[[f32; 3]]) -> (Self, Vec<u32>) {
            BucketKdTree::build(points)
        }
        fn len(&self) -> usize {
            BucketKdTree::len(self)
        }
        fn reported(&self, index: u32) -> ([f32; 3], usize) {
            (self.point(index as usize), index as usize)
        }
        fn knn(&self, q: [f32; 3], k: usize, r2: f32, heap: &mut KnnHeap) {
            self.nearest_k(q, k, r2, heap)
        }
        fn range(&self, q: [f32; 3], r2: f32, out: &mut Vec<Neighbor>) {
            self.within_radius_unsorted(q, r2, out)
        }
    }

    fn check<T: Searchable>(points: &[[f32; 3]], seed: u64) {
        let (tree, order) = T::build(points);
        assert_eq!(tree.len(), points.len());
        let mut rng = Rng::for_key(seed, 0, 0);
        let mut heap = KnnHeap::new(1);
        let mut out = Vec::new();
        for _ in 0..200 {
            let q = [
                rng.uniform() * 1.2 - 0.1,
                rng.uniform() * 1.2 - 0.1,
                rng.uniform() * 1.2 - 0.1,
            ];
            for k in [1usize, 5, 50, points.len() + 3] {
                for r2 in [f32::INFINITY, 0.01, 0.0] {
                    tree.knn(q, k, r2, &mut heap);
                    let got: Vec<f32> = heap.sorted().iter().map(|n| n.dist2).collect();
                    assert_eq!(got, brute(points, q, k, r2), "k {k} r2 {r2} n {}", points.len());
                    for n in heap.as_slice_unsorted() {
                        let (p, slot) = tree.reported(n.index);
                        assert_eq!(dist2(p, q), n.dist2);
                        assert_eq!(p, points[order[slot] as usize]);
                    }
                }
            }
            out.clear();
            tree.range(q, 0.04, &mut out);
            let mut got: Vec<f32> = out.iter().map(|n| n.dist2).collect();
            got.sort_by(f32::total_cmp);
            assert_eq!(got, brute(points, q, usize::MAX, 0.04));
        }
    }

    /// `n` points uniform in the unit cube.
    fn uniform_points(rng: &mut Rng, n: usize) -> Vec<[f32; 3]> {
        (0..n).map(|_| [rng.uniform(), rng.uniform(), rng.uniform()]).collect()
    }

    fn check_both(points: &[[f32; 3]], seed: u64) {
        check::<KdTree>(points, seed);
        check::<BucketKdTree>(points, seed);
    }

    #[test]
    fn both_trees_match_brute_force_on_random_and_degenerate_sets() {
        let mut rng = Rng::for_key(3, 0, 0);
        let random = uniform_points(&mut rng, 3000);
        check_both(&random, 1);
        let dup: Vec<[f32; 3]> = (0..500).map(|i| [0.5, 0.5, (i % 3) as f32 * 0.1]).collect();
        check_both(&dup, 2);
        let all_same: Vec<[f32; 3]> = vec![[0.2, 0.2, 0.2]; 100];
        check_both(&all_same, 7);
        let plane: Vec<[f32; 3]> = (0..1000).map(|_| [rng.uniform(), 0.25, rng.uniform()]).collect();
        check_both(&plane, 3);
        let line: Vec<[f32; 3]> = (0..700).map(|_| [0.3, rng.uniform(), 0.3]).collect();
        check_both(&line, 4);
        for n in [0usize, 1, 2, 15, 16, 17, 33] {
            check_both(&uniform_points(&mut rng, n), 10 + n as u64);
        }
    }

    /// The nearest accepted point, against brute force over the accepted
    /// points, for predicates that accept all, some, or none.
    #[test]
    fn nearest_where_is_the_nearest_accepted_point() {
        let mut rng = Rng::for_key(5, 0, 0);
        let points = uniform_points(&mut rng, 3000);
        let (tree, order) = BucketKdTree::build(&points);
        for modulus in [1u32, 3, 50, 5000] {
            let accepted = |input: u32| input.is_multiple_of(modulus);
            for _ in 0..200 {
                let q = [rng.uniform(), rng.uniform(), rng.uniform()];
                for r2 in [f32::INFINITY, 0.01, 0.0] {
                    let got = tree.nearest_where(q, r2, |i| accepted(order[i as usize]));
                    let want = points
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| accepted(*i as u32))
                        .map(|(_, &p)| dist2(p, q))
                        .filter(|&d| d < r2)
                        .min_by(f32::total_cmp);
                    assert_eq!(got.map(|n| n.dist2), want, "modulus {modulus} r2 {r2}");
                    if let Some(n) = got {
                        assert!(accepted(order[n.index as usize]));
                        assert_eq!(dist2(tree.point(n.index as usize), q), n.dist2);
                    }
                }
            }
        }
        assert_eq!(BucketKdTree::build(&[]).0.nearest_where([0.0; 3], 1.0, |_| true), None);
    }

    #[test]
    fn parallel_builds_match_brute_force() {
        let mut rng = Rng::for_key(9, 0, 0);
        let pts: Vec<[f32; 3]> = (0..200_000)
            .map(|_| [rng.uniform(), rng.uniform() * 0.1, rng.uniform()])
            .collect();
        let (tree, _) = BucketKdTree::build(&pts);
        let (heap_tree, _) = KdTree::build(&pts);
        let mut heap = KnnHeap::new(1);
        for _ in 0..50 {
            let q = [rng.uniform(), rng.uniform() * 0.1, rng.uniform()];
            let want = brute(&pts, q, 100, f32::INFINITY);
            tree.nearest_k(q, 100, f32::INFINITY, &mut heap);
            assert_eq!(heap.sorted().iter().map(|n| n.dist2).collect::<Vec<f32>>(), want);
            heap_tree.nearest_k(q, 100, f32::INFINITY, &mut heap);
            assert_eq!(heap.sorted().iter().map(|n| n.dist2).collect::<Vec<f32>>(), want);
        }
        // Same tree whatever the thread count.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| BucketKdTree::build(&pts).1);
        assert_eq!(one, BucketKdTree::build(&pts).1);
    }
}
