//! The k nearest candidates of a search, keyed by squared distance.
//!
//! For small k a bounded max-heap: the farthest candidate is at the root,
//! so it is the one replaced when a nearer one is found, and its distance
//! prunes the search. For large k (above [`HEAP_MAX_K`]) each replacement
//! costs a sift of `log k` dependent steps; there the candidates go into an
//! unsorted buffer of up to `2k` instead, compacted to the k nearest by a
//! selection (`select_nth_unstable`, linear) each time it fills — O(1) per
//! candidate amortised, at the price of a bound that tightens only at each
//! compaction. A search ends with [`KnnHeap::finish`] (the trees call it),
//! after which both modes hold exactly the k nearest.

/// Largest k kept as a heap; larger k use the compacted buffer.
pub const HEAP_MAX_K: usize = 32;

/// One neighbour: squared distance and the point's index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbor {
    pub dist2: f32,
    pub index: u32,
}

#[derive(Clone, Debug, Default)]
pub struct KnnHeap {
    items: Vec<Neighbor>,
    k: usize,
    /// Buffered mode: every kept candidate is nearer than this, and at
    /// least k candidates seen are no farther (∞ until k were seen).
    bound: f32,
}

impl KnnHeap {
    pub fn new(k: usize) -> Self {
        let mut h = KnnHeap::default();
        h.reset(k);
        h
    }

    fn buffered(&self) -> bool {
        self.k > HEAP_MAX_K
    }

    /// Empties the heap and sets a new capacity (reuses the allocation).
    pub fn reset(&mut self, k: usize) {
        self.items.clear();
        self.k = k;
        self.bound = f32::INFINITY;
        let room = if self.buffered() { 2 * k } else { k };
        self.items.reserve(room);
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn is_full(&self) -> bool {
        self.items.len() >= self.k
    }

    /// Squared distance of the farthest kept candidate (∞ while not full);
    /// during a buffered search, a bound no nearer than the final one.
    #[inline]
    pub fn max_dist2(&self) -> f32 {
        if self.buffered() {
            self.bound
        } else if self.is_full() {
            self.items.first().map_or(f32::INFINITY, |n| n.dist2)
        } else {
            f32::INFINITY
        }
    }

    /// Offers a candidate; kept if the heap has room or it is nearer than the farthest.
    #[inline]
    pub fn push(&mut self, n: Neighbor) {
        if self.k == 0 {
            return;
        }
        if self.buffered() {
            self.push_buffered(n);
        } else if !self.is_full() || n.dist2 < self.items[0].dist2 {
            self.push_heap(n);
        }
    }

    /// Heap mode: keeps `n`, which is nearer than the farthest kept when
    /// the heap is full (the caller checks).
    #[inline]
    fn push_heap(&mut self, n: Neighbor) {
        if self.items.len() < self.k {
            self.items.push(n);
            self.sift_up(self.items.len() - 1);
        } else {
            self.items[0] = n;
            self.sift_down(0);
        }
    }

    /// Offers the points `first, first + 1, …` at squared distances
    /// `d2`, skipping those at `cap` or farther; returns the bound the
    /// search may prune with afterwards: `cap`, or nearer once k are kept.
    /// One leaf of a tree at a time, the mode chosen once per leaf rather
    /// than once per point.
    #[inline]
    pub fn offer(&mut self, d2: &[f32], first: u32, cap: f32) -> f32 {
        if self.k == 0 {
            return cap;
        }
        if self.buffered() {
            let mut bound = cap.min(self.bound);
            for (i, &d) in d2.iter().enumerate() {
                if d < bound {
                    self.push_buffered(Neighbor {
                        dist2: d,
                        index: first + i as u32,
                    });
                    bound = cap.min(self.bound);
                }
            }
            return bound;
        }
        let mut bound = if self.is_full() {
            cap.min(self.items[0].dist2)
        } else {
            cap
        };
        for (i, &d) in d2.iter().enumerate() {
            if d < bound {
                self.push_heap(Neighbor {
                    dist2: d,
                    index: first + i as u32,
                });
                if self.is_full() {
                    bound = cap.min(self.items[0].dist2);
                }
            }
        }
        bound
    }

    #[inline]
    fn push_buffered(&mut self, n: Neighbor) {
        if n.dist2 >= self.bound {
            return;
        }
        self.items.push(n);
        let len = self.items.len();
        if len == self.k && self.bound == f32::INFINITY {
            self.bound = self.farthest();
        } else if len == 2 * self.k {
            self.compact();
        }
    }

    fn farthest(&self) -> f32 {
        self.items.iter().fold(0.0, |m, c| c.dist2.max(m))
    }

    /// Keeps the k nearest buffered candidates; the bound becomes the
    /// farthest of them.
    fn compact(&mut self) {
        let k = self.k;
        self.items
            .select_nth_unstable_by(k - 1, |a, b| a.dist2.total_cmp(&b.dist2));
        self.items.truncate(k);
        self.bound = self.items[k - 1].dist2;
    }

    /// Ends a search: afterwards the heap holds the k nearest candidates
    /// offered (fewer if fewer were), and [`Self::max_dist2`] is exact.
    pub fn finish(&mut self) {
        if !self.buffered() {
            return;
        }
        if self.items.len() > self.k {
            self.compact();
        } else if self.is_full() {
            self.bound = self.farthest();
        }
    }

    fn sift_up(&mut self, mut i: usize) {
        while i > 0 {
            let parent = (i - 1) / 2;
            if self.items[parent].dist2 >= self.items[i].dist2 {
                break;
            }
            self.items.swap(parent, i);
            i = parent;
        }
    }

    fn sift_down(&mut self, mut i: usize) {
        let n = self.items.len();
        loop {
            let l = 2 * i + 1;
            if l >= n {
                break;
            }
            let r = l + 1;
            let c = if r < n && self.items[r].dist2 > self.items[l].dist2 {
                r
            } else {
                l
            };
            if self.items[c].dist2 <= self.items[i].dist2 {
                break;
            }
            self.items.swap(c, i);
            i = c;
        }
    }

    /// The kept neighbours, in heap order (unsorted).
    pub fn as_slice_unsorted(&self) -> &[Neighbor] {
        &self.items
    }

    /// The kept neighbours sorted by distance, nearest first.
    pub fn sorted(&self) -> Vec<Neighbor> {
        let mut v = self.items.clone();
        v.sort_by(|a, b| a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index)));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn keeps_the_k_smallest() {
        let mut rng = Rng::for_key(1, 0, 0);
        let values: Vec<f32> = (0..1000).map(|_| rng.uniform()).collect();
        let mut h = KnnHeap::new(17);
        for (i, &v) in values.iter().enumerate() {
            h.push(Neighbor {
                dist2: v,
                index: i as u32,
            });
        }
        let mut want = values.clone();
        want.sort_by(f32::total_cmp);
        let got: Vec<f32> = h.sorted().iter().map(|n| n.dist2).collect();
        assert_eq!(got, want[..17]);
        assert_eq!(h.max_dist2(), want[16]);
    }

    /// Both modes keep the same k nearest, for k on either side of
    /// [`HEAP_MAX_K`], fewer offered than k included.
    #[test]
    fn heap_and_buffer_keep_the_k_smallest() {
        let mut rng = Rng::for_key(2, 0, 0);
        let values: Vec<f32> = (0..5000).map(|_| rng.uniform()).collect();
        for (k, offered) in [
            (HEAP_MAX_K, 5000),
            (HEAP_MAX_K + 1, 5000),
            (200, 5000),
            (200, 150),
            (200, 350),
        ] {
            let mut h = KnnHeap::new(k);
            for (i, &v) in values[..offered].iter().enumerate() {
                h.push(Neighbor {
                    dist2: v,
                    index: i as u32,
                });
            }
            h.finish();
            let mut want = values[..offered].to_vec();
            want.sort_by(f32::total_cmp);
            want.truncate(k);
            let got: Vec<f32> = h.sorted().iter().map(|n| n.dist2).collect();
            assert_eq!(got, want, "k = {k}, {offered} offered");
            let full_max = if offered >= k { want[k - 1] } else { f32::INFINITY };
            assert_eq!(h.max_dist2(), full_max, "k = {k}, {offered} offered");
        }
    }
}
