//! Our 8-wide BVH and its traversal: the ray caster's hot loop.
//!
//! obvhs builds the tree (a binary BVH by PLOC, reinsertion and SAH leaf
//! collapse: the quality work); this module flattens it into nodes of eight
//! child boxes quantised to 8 bits per plane (128 bytes, two cache lines)
//! and traverses them nearest child first, prefetching what it stacks.
//! Why not obvhs's own CWBVH traversal: it clamped the entry distance at an
//! absolute 1e-4 (we had to traverse in a unit frame, and still lost hits
//! nearer than 10⁻⁴ of the scene: contact shadows), and ours ran 10–25 %
//! more rays per second on cornell-glass (docs/performance.md). The slab
//! test is compiled twice — AVX2, picked at run time, and portable — with
//! the same operations in the same order, so both give the same bits.
//!
//! Slab test: Williams et al., "An efficient and robust ray–box
//! intersection algorithm" (2005), with the far distance widened as Ize,
//! "Robust BVH ray traversal" (JCGT 2013) shows is enough for no float
//! rounding to miss a box the ray passes through (`FAR_WIDENING`).

use glam::Vec3A;
use obvhs::bvh2::Bvh2;
use std::mem::MaybeUninit;

/// Children per node.
pub(super) const WIDTH: usize = 8;

/// Far distances are widened by `1 + 2γ₅` (`γₙ = nε / (1 − nε)`,
/// `ε = 2⁻²⁴`): Ize (2013) shows `1 + 2γ₃` covers the rounding of
/// `(p − o)·(1/d)`; a quantised plane `(c + q·step)·(1/d)` with
/// `c = corner − o` rounds twice more.
const FAR_WIDENING: f32 = 1.0 + 2.0 * (5.0 * f32::EPSILON * 0.5) / (1.0 - 5.0 * f32::EPSILON * 0.5);

/// Quantisation levels per axis of a node's box.
const LEVELS: f64 = 255.0;

/// One node: eight child boxes, quantised to 8 bits per plane against the
/// node's own box (Ylitie et al., "Efficient incoherent ray traversal on
/// GPUs through compressed wide BVHs", HPG 2017), and what each child is.
/// 128 bytes — two cache lines where float planes took four: traversal
/// waits on memory more than it computes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    /// The node box's low corner, the planes' zero.
    corner: [f32; 3],
    /// Plane spacing per axis: a power of two, so `q · step` is exact.
    step: [f32; 3],
    /// Child planes in steps from `corner`, one row per plane: lo x, hi x,
    /// lo y, hi y, lo z, hi z. Lo rounded down and hi up: each child's
    /// quantised box contains its true box.
    q: [[u8; WIDTH]; 6],
    /// Inner child: its node index. Leaf child:
    /// `LEAF | (count − 1) << COUNT_SHIFT | leaf index`.
    child: [u32; WIDTH],
    /// A bit per slot in use.
    used: u8,
}

impl Node {
    /// A node for children inside the box `lo..hi`.
    fn new(lo: Vec3A, hi: Vec3A) -> Node {
        let step = [0, 1, 2].map(|a| quantum(lo[a], hi[a]));
        Node {
            corner: lo.to_array(),
            step,
            q: [[0; WIDTH]; 6],
            child: [0; WIDTH],
            used: 0,
        }
    }

    fn set_box(&mut self, slot: usize, min: Vec3A, max: Vec3A) {
        for a in 0..3 {
            let (c, step) = (f64::from(self.corner[a]), f64::from(self.step[a]));
            // Exact in f64 (f32 inputs, power-of-two step). The box lies
            // inside the node's, so the levels lie in 0..=255.
            let lo = ((f64::from(min[a]) - c) / step).floor();
            let hi = ((f64::from(max[a]) - c) / step).ceil();
            debug_assert!(0.0 <= lo && hi <= LEVELS, "child box outside its node's");
            self.q[2 * a][slot] = lo as u8;
            self.q[2 * a + 1][slot] = hi as u8;
        }
        self.used |= 1 << slot;
    }
}

/// The smallest power of two `step` with `lo + 255·step ≥ hi`, at least
/// one f32 ulp of the box's coordinates (so planes are distinct floats) and
/// never subnormal.
fn quantum(lo: f32, hi: f32) -> f32 {
    let extent = (f64::from(hi) - f64::from(lo)).max(0.0);
    let floor = (f64::from(lo.abs().max(hi.abs())) * f64::from(f32::EPSILON)).max(f64::from(f32::MIN_POSITIVE));
    let exp = (extent / LEVELS).max(floor).log2().ceil() as i32;
    let step = 2f64.powi(exp);
    // log2's rounding may leave one level short.
    let step = if step * LEVELS < extent { step * 2.0 } else { step };
    step as f32
}

/// A ray prepared for slab tests: its origin, `1 / d`, and which plane of
/// each axis it meets first (the lo plane where `d` is positive).
#[derive(Clone, Copy, Debug)]
pub(super) struct BoxRay {
    origin: [f32; 3],
    inv: [f32; 3],
    near: [usize; 3],
}

impl BoxRay {
    pub(super) fn new(origin: Vec3A, dir: Vec3A) -> BoxRay {
        // A zero component becomes a tiny one of the same sign: its planes
        // are then at ±huge (finite) distances instead of 0·∞ = NaN.
        // Whole-vector operations: one division for the three components
        // instead of three in a row (bit-identical).
        let tiny = Vec3A::splat(1e-30);
        let d = Vec3A::select(dir.abs().cmplt(tiny), tiny.copysign(dir), dir);
        let inv = (Vec3A::ONE / d).to_array();
        BoxRay {
            origin: origin.to_array(),
            inv,
            near: [0, 1, 2].map(|a| 2 * a + usize::from(inv[a] < 0.0)),
        }
    }
}

/// The flattened tree. Node 0 is the root.
pub(super) struct WideBvh {
    nodes: Vec<Node>,
}

/// Traversal stack entry: a node to visit and the ray's entry distance.
type Entry = (u32, f32);

/// Entries kept on the call stack; a deeper stack, which ordered
/// traversal of a sane tree does not reach, spills to the heap.
const INLINE_STACK: usize = 48;

/// The traversal stack. Its inline entries start uninitialised: zeroing
/// them was paid per ray (a 256-entry array cost 6 % of traversal time in
/// memset; 48 entries 13 stores a ray, 0.6 % of a path-traced render's
/// instructions on sds, whose rays test ≈ 2 nodes). The array is written
/// `[const { MaybeUninit::uninit() }; N]`: the non-`const` repeat of
/// `MaybeUninit::uninit()` was still zeroed (rustc 1.95).
struct Stack {
    inline: [MaybeUninit<Entry>; INLINE_STACK],
    len: usize,
    spill: Vec<Entry>,
}

impl Stack {
    #[inline(always)]
    fn new() -> Stack {
        Stack {
            inline: [const { MaybeUninit::uninit() }; INLINE_STACK],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    fn push(&mut self, e: Entry) {
        if self.len < INLINE_STACK {
            self.inline[self.len].write(e);
            self.len += 1;
        } else {
            self.spill.push(e);
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if let Some(e) = self.spill.pop() {
            return Some(e);
        }
        self.len = self.len.checked_sub(1)?;
        // SAFETY: entries below `len` were written by `push` (`len` only
        // grows there, after the write, and shrinks here).
        #[allow(unsafe_code)]
        Some(unsafe { self.inline[self.len].assume_init() })
    }
}

impl WideBvh {
    /// See [`super::huge_pages`].
    pub(super) fn advise_huge_pages(&self) {
        super::huge_pages::advise(&self.nodes);
    }

    pub(super) fn memory_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
    }

    /// Flattens `bvh2`, whose leaves index `primitive_indices` (the triangle
    /// slots of a leaf are `first_index .. first_index + prim_count`).
    /// Returns the tree and its leaves, numbered as traversal names them:
    /// leaf `i` holds the slots `leaves[i].0 .. leaves[i].0 + leaves[i].1`.
    pub(super) fn from_bvh2(bvh2: &Bvh2) -> (WideBvh, Vec<(u32, u32)>) {
        let b = &bvh2.nodes;
        let root = &b[0];
        let mut nodes = vec![Node::new(root.aabb.min, root.aabb.max)];
        let mut leaves = Vec::new();
        let mut leaf = |first: u32, count: u32| {
            leaves.push((first, count));
            leaf_child(leaves.len() as u32 - 1, count)
        };
        // (binary node whose children fill wide node, wide node)
        let mut work = vec![(0usize, 0usize)];
        if root.prim_count > 0 {
            // A root that is itself a leaf: one child.
            nodes[0].set_box(0, root.aabb.min, root.aabb.max);
            nodes[0].child[0] = leaf(root.first_index, root.prim_count);
            work.clear();
        }
        while let Some((bin, wide)) = work.pop() {
            let children = widest_children(bvh2, bin);
            // The node's box is the union of its children's, whatever
            // obvhs's refit left in `b[bin]`: quantised child boxes must lie
            // inside it.
            let (lo, hi) = children
                .iter()
                .fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(lo, hi), &c| {
                    (lo.min(b[c].aabb.min), hi.max(b[c].aabb.max))
                });
            nodes[wide] = Node::new(lo, hi);
            for (slot, &c) in children.iter().enumerate() {
                let n = &b[c];
                nodes[wide].set_box(slot, n.aabb.min, n.aabb.max);
                nodes[wide].child[slot] = if n.prim_count > 0 {
                    leaf(n.first_index, n.prim_count)
                } else {
                    work.push((c, nodes.len()));
                    nodes.push(Node::new(n.aabb.min, n.aabb.max)); // filled when popped
                    (nodes.len() - 1) as u32
                };
            }
        }
        (WideBvh { nodes }, leaves)
    }

    /// Visits the leaves `ray` may hit, nearest first, until
    /// `leaf.test(index, count, t_max)` has nothing nearer to find (see
    /// [`LeafTest`]; `prims[index]` is prefetched when the leaf is
    /// stacked). With `any_hit`, stops at the first hit. Returns the
    /// nearest hit distance found, if any.
    ///
    /// One of the crate's few `unsafe` sites (with `prefetch` and the stack):
    /// calling the AVX2 build, sound only on a CPU that has AVX2 — checked
    /// on the line before.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(super) fn traverse<P>(
        &self,
        prims: &[P],
        ray: &BoxRay,
        t_max: f32,
        any_hit: bool,
        leaf: impl LeafTest,
    ) -> Option<f32> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.traverse_avx2(prims, ray, t_max, any_hit, leaf) };
        }
        self.traverse_in(prims, ray, t_max, any_hit, leaf, slab_test)
    }

    /// The same loop compiled with AVX2: eight slab tests per instruction.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn traverse_avx2<P>(
        &self,
        prims: &[P],
        ray: &BoxRay,
        t_max: f32,
        any_hit: bool,
        leaf: impl LeafTest,
    ) -> Option<f32> {
        self.traverse_in(prims, ray, t_max, any_hit, leaf, |n, r, t| avx2::slab_test(n, r, t))
    }

    #[inline(always)]
    fn traverse_in<P>(
        &self,
        prims: &[P],
        ray: &BoxRay,
        mut t_max: f32,
        any_hit: bool,
        mut leaf: impl LeafTest,
        slab: impl Fn(&Node, &BoxRay, f32) -> (u32, [f32; WIDTH]),
    ) -> Option<f32> {
        let mut found = None;
        let mut stack = Stack::new();
        let mut cur = 0u32; // the root, an inner node
        loop {
            if cur & LEAF == 0 {
                let n = &self.nodes[cur as usize];
                let (mask, t_near) = slab(n, ray, t_max);
                if let Some(next) = visit_order(&self.nodes, prims, n, mask, &t_near, &mut stack) {
                    cur = next;
                    continue;
                }
            } else {
                let (index, count) = leaf_range(cur);
                if let Some(t) = leaf.test(index, count, t_max) {
                    t_max = t;
                    found = Some(t);
                    if any_hit {
                        return found;
                    }
                }
            }
            // Pop the nearest stacked child the ray still reaches.
            cur = loop {
                let Some((c, t)) = stack.pop() else {
                    return found;
                };
                if t <= t_max {
                    break c;
                }
            };
        }
    }
}

/// What traversal does at a leaf: tests leaf `index`'s `count` triangles
/// and returns the distance of a hit nearer than `t_max`, if any.
///
/// A trait rather than a closure so that the implementations can say
/// `#[inline(always)]`: the leaf test is most of a traversal's work, and
/// as a closure LLVM stopped inlining it into the AVX2 loop once it grew
/// (9 % of a path-traced render went to the call).
pub(super) trait LeafTest {
    fn test(&mut self, index: u32, count: u32, t_max: f32) -> Option<f32>;
}

/// The child to visit next among those `mask` marks, nearest first; the
/// others go on the stack so that they pop nearest first. One or two hit
/// children (the common cases) cost no sort.
#[inline(always)]
fn visit_order<P>(
    nodes: &[Node],
    prims: &[P],
    n: &Node,
    mut mask: u32,
    t: &[f32; WIDTH],
    stack: &mut Stack,
) -> Option<u32> {
    let take = |mask: &mut u32| {
        let i = mask.trailing_zeros() as usize;
        *mask &= *mask - 1;
        (n.child[i], t[i])
    };
    // Every child the ray enters is fetched before the order is worked
    // out: the stacked ones are read later, and the nearest, read next,
    // gets the ordering's instructions as a head start on its load.
    let mut m = mask;
    while m != 0 {
        let c = take(&mut m).0;
        if c & LEAF == 0 {
            prefetch(&nodes[c as usize], std::mem::size_of::<Node>());
        } else {
            prefetch(
                &prims[(leaf_range(c).0 >> LANE_BITS) as usize],
                std::mem::size_of::<P>(),
            );
        }
    }
    if mask == 0 {
        return None;
    }
    let a = take(&mut mask);
    if mask == 0 {
        return Some(a.0);
    }
    let b = take(&mut mask);
    if mask == 0 {
        let (near, far) = if a.1 <= b.1 { (a, b) } else { (b, a) };
        stack.push(far);
        return Some(near.0);
    }
    // Three or more: sort them farthest first (insertion sort: at most
    // eight), stack all but the nearest.
    let mut hits = [(0u32, 0f32); WIDTH];
    let mut len = 0;
    let mut insert = |e: Entry| {
        let mut j = len;
        while j > 0 && hits[j - 1].1 < e.1 {
            hits[j] = hits[j - 1];
            j -= 1;
        }
        hits[j] = e;
        len += 1;
    };
    insert(a);
    insert(b);
    while mask != 0 {
        insert(take(&mut mask));
    }
    for &e in &hits[..len - 1] {
        stack.push(e);
    }
    Some(hits[len - 1].0)
}

/// The slab test of a node's eight boxes: a bit per box the ray enters
/// within `(0, t_max)`, and the entry distances. Plane distances are
/// `(c + q·step)·(1/d)` with `c = corner − o`: rounding errors relative to
/// distances from the ray's origin, not from the world's (a scene 10⁴ from
/// the origin traverses as one at it).
#[inline(always)]
fn slab_test(n: &Node, r: &BoxRay, t_max: f32) -> (u32, [f32; WIDTH]) {
    let dist = |p: usize, a: usize, i: usize| (n.corner[a] - r.origin[a] + f32::from(n.q[p][i]) * n.step[a]) * r.inv[a];
    let [nx, ny, nz] = r.near;
    let mut t_near = [0f32; WIDTH];
    let mut mask = 0u32;
    for (i, t) in t_near.iter_mut().enumerate() {
        let near = max(max(dist(nx, 0, i), dist(ny, 1, i)), max(dist(nz, 2, i), 0.0));
        let far = min(
            min(dist(nx ^ 1, 0, i), dist(ny ^ 1, 1, i)),
            min(dist(nz ^ 1, 2, i), t_max),
        );
        *t = near;
        mask |= u32::from(near <= far * FAR_WIDENING) << i;
    }
    (mask & u32::from(n.used), t_near)
}

/// `slab_test` in AVX2 intrinsics, the same operations in the same
/// order (the same bits): LLVM's own vectorisation of the portable loop
/// split it into 4 + 2 + 1 + 1 lanes.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{BoxRay, FAR_WIDENING, Node, WIDTH};
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn slab_test(n: &Node, r: &BoxRay, t_max: f32) -> (u32, [f32; WIDTH]) {
        let [nx, ny, nz] = r.near;
        let dist = |p: usize, a: usize| {
            let q = _mm_cvtsi64_si128(i64::from_le_bytes(n.q[p]));
            let q = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(q));
            let plane = _mm256_add_ps(
                _mm256_set1_ps(n.corner[a] - r.origin[a]),
                _mm256_mul_ps(q, _mm256_set1_ps(n.step[a])),
            );
            _mm256_mul_ps(plane, _mm256_set1_ps(r.inv[a]))
        };
        let near = _mm256_max_ps(
            _mm256_max_ps(dist(nx, 0), dist(ny, 1)),
            _mm256_max_ps(dist(nz, 2), _mm256_setzero_ps()),
        );
        let far = _mm256_min_ps(
            _mm256_min_ps(dist(nx ^ 1, 0), dist(ny ^ 1, 1)),
            _mm256_min_ps(dist(nz ^ 1, 2), _mm256_set1_ps(t_max)),
        );
        let far = _mm256_mul_ps(far, _mm256_set1_ps(FAR_WIDENING));
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32;
        (mask & u32::from(n.used), bytemuck::cast(near))
    }
}

/// Asks for the cache lines of a child (node or leaf triangles) as soon as
/// the ray is known to enter it: traversal is bound by memory latency, and
/// what is stacked for later is then often in cache when popped. (The
/// scene also asks for a hit triangle's shading data this way.)
#[inline(always)]
pub(crate) fn prefetch<T>(x: &T, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = (x as *const T).cast::<i8>();
        for offset in (0..bytes).step_by(64) {
            // SAFETY: a prefetch never faults, whatever the address.
            #[allow(unsafe_code)]
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(offset));
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (x, bytes);
}

/// `a < b ? a : b`, the form that compiles to one `minps`.
#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// The tag bit of a leaf child.
const LEAF: u32 = 1 << 31;
/// A leaf child's `count − 1` sits in the two bits below `LEAF`.
const COUNT_SHIFT: u32 = 29;
/// Triangles per leaf at most (what the two count bits hold).
pub(super) const MAX_LEAF: u32 = 4;

/// A leaf's index field, as the tree's owner sets it with
/// [`WideBvh::map_leaves`]: the item its test reads (a triangle pack, a
/// run of placed copies) `<< LANE_BITS`, plus the leaf's first lane in
/// it, so that small leaves can share a pack.
pub(super) const LANE_BITS: u32 = 2;

fn leaf_child(index: u32, count: u32) -> u32 {
    assert!((1..=MAX_LEAF).contains(&count), "a leaf of {count} triangles");
    assert!(index < 1 << COUNT_SHIFT, "over 2^29 leaves");
    LEAF | (count - 1) << COUNT_SHIFT | index
}

/// `(leaf index, count)` of a leaf child.
#[inline(always)]
fn leaf_range(child: u32) -> (u32, u32) {
    (child & ((1 << COUNT_SHIFT) - 1), ((child >> COUNT_SHIFT) & 3) + 1)
}

impl WideBvh {
    /// Trees built apart, joined: `top` is an obvhs tree over their root
    /// boxes, one part a leaf; each of its leaves becomes an edge to that
    /// part's root. The parts' leaves keep their index fields.
    pub(super) fn joined(top: &Bvh2, parts: Vec<WideBvh>) -> WideBvh {
        let (head, leaves) = WideBvh::from_bvh2(top);
        let mut nodes = head.nodes;
        let top_len = nodes.len();
        let mut roots = Vec::with_capacity(parts.len());
        for part in parts {
            let base = nodes.len() as u32;
            roots.push(base);
            nodes.extend(part.nodes.into_iter().map(|mut n| {
                for slot in 0..WIDTH {
                    if n.used & (1 << slot) != 0 && n.child[slot] & LEAF == 0 {
                        n.child[slot] += base;
                    }
                }
                n
            }));
        }
        for n in &mut nodes[..top_len] {
            for slot in 0..WIDTH {
                let c = n.child[slot];
                if n.used & (1 << slot) != 0 && c & LEAF != 0 {
                    let (leaf, count) = leaf_range(c);
                    assert_eq!(count, 1, "one part a leaf");
                    let part = top.primitive_indices[leaves[leaf as usize].0 as usize];
                    n.child[slot] = roots[part as usize];
                }
            }
        }
        WideBvh { nodes }
    }

    /// Replaces each leaf's index field `i` (as [`Self::from_bvh2`]
    /// numbered it) by `code(i)`, keeping its count: see [`LANE_BITS`].
    pub(super) fn map_leaves(&mut self, code: impl Fn(u32) -> u32) {
        for n in &mut self.nodes {
            for slot in 0..WIDTH {
                let c = n.child[slot];
                if n.used & (1 << slot) != 0 && c & LEAF != 0 {
                    let (index, count) = leaf_range(c);
                    n.child[slot] = leaf_child(code(index), count);
                }
            }
        }
    }
}

/// Up to eight descendants of the inner binary node `bin` that cover it:
/// its two children, then repeatedly the inner one with the largest
/// surface area replaced by its own two (the usual BVH2 → BVH8 collapse).
fn widest_children(bvh2: &Bvh2, bin: usize) -> Vec<usize> {
    let b = &bvh2.nodes;
    let first = b[bin].first_index as usize;
    let mut children = vec![first, first + 1];
    while children.len() < WIDTH {
        let widest = children
            .iter()
            .enumerate()
            .filter(|(_, c)| b[**c].prim_count == 0)
            .max_by(|x, y| b[*x.1].aabb.half_area().total_cmp(&b[*y.1].aabb.half_area()));
        let Some((i, &c)) = widest else { break };
        let f = b[c].first_index as usize;
        children[i] = f;
        children.push(f + 1);
    }
    children
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use obvhs::{BvhBuildParams, aabb::Aabb, bvh2::builder::build_bvh2};

    #[test]
    fn quantum_is_a_power_of_two_spanning_the_box() {
        for (lo, hi) in [
            (0.0, 1.0),
            (-3.5, 1e-3),
            (1e4, 1e4 + 0.01),
            (-1e30, 1e30),
            (2.0, 2.0),
            (0.0, 0.0),
        ] {
            let step = quantum(lo, hi);
            assert!(step > 0.0 && step.is_finite(), "{lo}..{hi}: {step}");
            assert_eq!(step.to_bits() & 0x007f_ffff, 0, "{step} is not a power of two");
            assert!(
                f64::from(lo) + LEVELS * f64::from(step) >= f64::from(hi),
                "{lo}..{hi}: {step}"
            );
            // Not wastefully coarse: half the step would also not do, or
            // the step is the one-ulp floor.
            let ulp = (f64::from(lo.abs().max(hi.abs())) * f64::from(f32::EPSILON)).max(f64::from(f32::MIN_POSITIVE));
            assert!(f64::from(lo) + LEVELS * f64::from(step) * 0.5 < f64::from(hi) || f64::from(step) <= 2.0 * ulp);
        }
    }

    #[test]
    fn quantised_boxes_contain_the_true_ones() {
        let mut rng = Rng::for_key(7, 0, 0);
        for _ in 0..1000 {
            let v = |rng: &mut Rng| Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * 200.0 - 100.0;
            let (a, b, c, d) = (v(&mut rng), v(&mut rng), v(&mut rng), v(&mut rng));
            let (plo, phi) = (a.min(b).min(c).min(d), a.max(b).max(c).max(d));
            let mut n = Node::new(plo, phi);
            let (lo, hi) = (c.min(d), c.max(d));
            n.set_box(3, lo, hi);
            for a in 0..3 {
                let plane = |p: usize| f64::from(n.corner[a]) + f64::from(n.q[p][3]) * f64::from(n.step[a]);
                assert!(plane(2 * a) <= f64::from(lo[a]) && plane(2 * a + 1) >= f64::from(hi[a]));
            }
            assert_eq!(n.used, 1 << 3);
        }
    }

    /// Triangles as obvhs boxes, a wide BVH over them, and a brute-force
    /// box-hit list to compare traversal with.
    /// A closure as a [`LeafTest`].
    struct Leaf<F>(F);

    impl<F: FnMut(u32, u32, f32) -> Option<f32>> LeafTest for Leaf<F> {
        fn test(&mut self, index: u32, count: u32, t_max: f32) -> Option<f32> {
            (self.0)(index, count, t_max)
        }
    }

    /// Returns the tree, its leaves and the slot order.
    fn tree(boxes: &[Aabb]) -> (WideBvh, Vec<(u32, u32)>, Vec<u32>) {
        let params = BvhBuildParams {
            max_prims_per_leaf: MAX_LEAF,
            ..BvhBuildParams::medium_build()
        };
        let bvh2 = build_bvh2(boxes, params, &mut std::time::Duration::default());
        let (bvh, leaves) = WideBvh::from_bvh2(&bvh2);
        (bvh, leaves, bvh2.primitive_indices)
    }

    /// The nearest box entry along the ray, by brute force (slabs in f64).
    fn nearest_entry(boxes: &[Aabb], o: Vec3A, d: Vec3A) -> Option<f64> {
        boxes
            .iter()
            .filter_map(|b| {
                let (mut t0, mut t1) = (0f64, f64::INFINITY);
                for a in 0..3 {
                    let inv = 1.0 / f64::from(d[a]);
                    let (x0, x1) = (
                        (f64::from(b.min[a]) - f64::from(o[a])) * inv,
                        (f64::from(b.max[a]) - f64::from(o[a])) * inv,
                    );
                    t0 = t0.max(x0.min(x1));
                    t1 = t1.min(x0.max(x1));
                }
                (t0 <= t1).then_some(t0)
            })
            .min_by(f64::total_cmp)
    }

    /// Traversal that reports each leaf box's entry distance as its "hit":
    /// the nearest must be the brute-force nearest, so no box is missed.
    fn check(boxes: &[Aabb], rays: usize, seed: u64) {
        let (bvh, leaves, order) = tree(boxes);
        let mut rng = Rng::for_key(seed, 0, 0);
        let (lo, hi) = boxes.iter().fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(l, h), b| {
            (l.min(b.min), h.max(b.max))
        });
        for _ in 0..rays {
            let u = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform());
            let o = lo + (hi - lo) * (u * 1.4 - 0.2);
            let d = Vec3A::from(crate::sampling::uniform_sphere(rng.uniform2()));
            let want = nearest_entry(boxes, o, d);
            let got = bvh.traverse(
                &leaves,
                &BoxRay::new(o, d),
                f32::INFINITY,
                false,
                Leaf(|leaf, count, t_max| {
                    let (first, n) = leaves[leaf as usize];
                    assert_eq!(n, count);
                    let slots = first as usize..(first + count) as usize;
                    let t = nearest_entry(&slots.map(|s| boxes[order[s] as usize]).collect::<Vec<_>>(), o, d)? as f32;
                    (t < t_max).then_some(t)
                }),
            );
            match (got, want) {
                (None, None) => {}
                (Some(g), Some(w)) => assert!((f64::from(g) - w).abs() <= 1e-5 * w.max(1e-3), "{g} vs {w}"),
                (g, w) => panic!("traversal {g:?}, brute force {w:?}"),
            }
        }
    }

    fn random_boxes(n: usize, size: f32, offset: Vec3A, seed: u64) -> Vec<Aabb> {
        let mut rng = Rng::for_key(seed, 1, 0);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * size + offset;
                let e = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * size * 0.05;
                Aabb::new(c - e, c + e)
            })
            .collect()
    }

    #[test]
    fn traversal_finds_the_nearest_box_at_every_scale_and_offset() {
        for (size, offset) in [(1.0, 0.0), (1e-6, 0.0), (1e6, 0.0), (1.0, 1e4), (1e-3, -50.0)] {
            check(&random_boxes(3000, size, Vec3A::splat(offset), 3), 300, 5);
        }
    }

    #[test]
    fn a_root_leaf_and_flat_boxes_traverse() {
        check(&random_boxes(3, 1.0, Vec3A::ZERO, 4), 200, 6);
        // Boxes flat in z (a tiled floor), rays straight down included.
        let flat: Vec<Aabb> = (0..400)
            .map(|i| {
                let c = Vec3A::new((i % 20) as f32, (i / 20) as f32, 0.0);
                Aabb::new(c, c + Vec3A::new(1.0, 1.0, 0.0))
            })
            .collect();
        check(&flat, 300, 7);
        let (bvh, leaves, _) = tree(&flat);
        let down = bvh.traverse(
            &leaves,
            &BoxRay::new(Vec3A::new(3.5, 4.5, 2.0), -Vec3A::Z),
            f32::INFINITY,
            true,
            Leaf(|_, _, t| (t > 2.0).then_some(2.0)),
        );
        assert_eq!(down, Some(2.0));
    }

    #[test]
    fn the_stack_spills_past_its_inline_entries_and_pops_in_order() {
        let mut s = Stack::new();
        for i in 0..3 * INLINE_STACK as u32 {
            s.push((i, i as f32));
        }
        for i in (0..3 * INLINE_STACK as u32).rev() {
            assert_eq!(s.pop(), Some((i, i as f32)));
        }
        assert_eq!(s.pop(), None);
    }

    #[test]
    fn identical_boxes_visit_every_leaf_once() {
        // 4000 copies of one box: as deep a tree as obvhs makes, every leaf
        // entered at the same distance.
        let same = vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); 4000];
        let (bvh, leaves, _) = tree(&same);
        let mut seen = vec![0; leaves.len()];
        let got = bvh.traverse(
            &leaves,
            &BoxRay::new(Vec3A::new(0.5, 0.5, -1.0), Vec3A::Z),
            f32::INFINITY,
            false,
            Leaf(|leaf: u32, _, _| {
                seen[leaf as usize] += 1;
                None
            }),
        );
        assert_eq!(got, None);
        assert!(seen.iter().all(|&n| n == 1), "every leaf visited once");
        assert_eq!(leaves.iter().map(|l| l.1).sum::<u32>(), 4000);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    #[allow(unsafe_code)]
    fn avx2_and_portable_slab_tests_agree_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let boxes = random_boxes(2000, 10.0, Vec3A::splat(-3.0), 8);
        let (bvh, _, _) = tree(&boxes);
        let mut rng = Rng::for_key(9, 0, 0);
        for n in &bvh.nodes {
            let o = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * 14.0 - 5.0;
            let mut d = Vec3A::from(crate::sampling::uniform_sphere(rng.uniform2()));
            if rng.uniform() < 0.2 {
                d.x = 0.0; // the tiny-component path
            }
            let r = BoxRay::new(o, d);
            let t_max = if rng.uniform() < 0.5 {
                f32::INFINITY
            } else {
                rng.uniform() * 20.0
            };
            let (m0, t0) = slab_test(n, &r, t_max);
            // SAFETY: AVX2 checked above.
            let (m1, t1) = unsafe { avx2::slab_test(n, &r, t_max) };
            assert_eq!(m0, m1);
            for i in 0..WIDTH {
                if m0 >> i & 1 == 1 {
                    assert_eq!(t0[i].to_bits(), t1[i].to_bits());
                }
            }
        }
    }
}
