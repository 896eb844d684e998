//! A bounded max-heap of the k nearest candidates, keyed by squared
//! distance: the farthest candidate is at the root, so it is the one
//! replaced when a nearer one is found, and its distance prunes the search.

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
}

impl KnnHeap {
    pub fn new(k: usize) -> Self {
        KnnHeap {
            items: Vec::with_capacity(k),
            k,
        }
    }

    /// Empties the heap and sets a new capacity (reuses the allocation).
    pub fn reset(&mut self, k: usize) {
        self.items.clear();
        self.items.reserve(k);
        self.k = k;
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

    /// Squared distance of the farthest kept candidate (∞ while not full).
    #[inline]
    pub fn max_dist2(&self) -> f32 {
        if self.is_full() {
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
        if self.items.len() < self.k {
            self.items.push(n);
            self.sift_up(self.items.len() - 1);
        } else if n.dist2 < self.items[0].dist2 {
            self.items[0] = n;
            self.sift_down(0);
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
}
