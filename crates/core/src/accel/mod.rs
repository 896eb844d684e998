//! Ray-tracing acceleration: a BVH over the scene's own triangles (built
//! by `obvhs`, flattened and traversed by `wide_bvh`), each leaf's
//! triangles lanes of one `TriPack` (small leaves share one:
//! `share_packs`) tested four at a time; and, for meshes that
//! many nodes place (instancing), one BVH per mesh in its object space
//! under a top-level BVH over the placed copies (a two-level BVH: the
//! mesh's triangles are stored once however often it is placed).
//!
//! Triangle slots number every stored triangle: the world's first, then
//! each shared mesh's. Within one BVH the slots follow its packs' lanes,
//! so a pack's (and a leaf's) triangles are one contiguous run of slots.

use glam::{Vec3, Vec3A};
use obvhs::{BvhBuildParams, aabb::Aabb, bvh2::builder::build_bvh2, bvh2::builder::build_bvh2_from_tris};
use rayon::prelude::*;
use std::time::Duration;

pub(crate) mod huge_pages;
mod tri_pack;
mod wide_bvh;

pub(crate) use wide_bvh::prefetch;

use crate::geometry::{Bounds, Placement, Ray};
use tri_pack::{LANES, TriPack, lanes};
use wide_bvh::{BoxRay, LANE_BITS, LeafTest, MAX_LEAF, WideBvh};

/// [`Hit::instance`] of a hit on the world's own triangles.
pub const NO_INSTANCE: u32 = u32::MAX;

/// A closest hit: triangle slot, barycentrics of vertices 1 and 2, and
/// the placed copy it belongs to.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub prim: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
    /// Which placed copy of a shared mesh was hit ([`Accel::placement`]),
    /// or [`NO_INSTANCE`].
    pub instance: u32,
    /// The pack that holds the triangle: [`Accel::hit_triangle`] reads
    /// the pack just tested (in cache) instead of looking it up.
    pack: u32,
}

/// A triangle as its vertex 0 and two edges.
#[derive(Clone, Copy, Debug, Default)]
pub struct Triangle {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
}

impl Triangle {
    /// Point at barycentrics `(b1, b2)`: computed from the vertices, not
    /// from `o + t·d`, so it lies on the triangle to float precision.
    pub fn point(&self, b1: f32, b2: f32) -> Vec3 {
        self.v0 + b1 * self.e1 + b2 * self.e2
    }

    /// Unit geometric normal `(v1−v0)×(v2−v0)`.
    pub fn normal(&self) -> Vec3 {
        self.e1.cross(self.e2).try_normalize().unwrap_or(Vec3::Z)
    }

    pub fn area(&self) -> f32 {
        0.5 * self.e1.cross(self.e2).length()
    }

    pub fn vertices(&self) -> [Vec3; 3] {
        [self.v0, (self.v0 + self.e1), (self.v0 + self.e2)]
    }

    /// The triangle moved by `p` (vertex order kept).
    fn placed(&self, p: &Placement) -> Triangle {
        Triangle {
            v0: p.point(self.v0),
            e1: p.vector(self.e1),
            e2: p.vector(self.e2),
        }
    }
}

/// A mesh stored once, in its object space: its BVH, whose packs start
/// at the accel's pack `pack_base`.
struct SharedMesh {
    bvh: WideBvh,
    pack_base: u32,
}

/// A placed copy of a shared mesh.
#[derive(Clone, Copy, Debug)]
struct Instance {
    mesh: u32,
    placement: Placement,
}

/// Boxes and triangles are both in their BVH's own space (the world, or a
/// shared mesh's object space): the slab test and the triangle test are
/// relative, so a scene 10⁻⁶ or 10⁶ in size traverses alike
/// (tests/render_tests/tests/robustness.rs).
pub struct Accel {
    /// The BVH over the world's own triangles.
    world: Option<WideBvh>,
    meshes: Vec<SharedMesh>,
    /// The BVH over the placed copies' world boxes, one copy per leaf:
    /// leaf `i` is `instances[top_first[i]]`.
    top: Option<WideBvh>,
    instances: Vec<Instance>,
    top_first: Vec<u32>,
    /// The triangle packs, the world's first, then each mesh's; a pack
    /// holds one leaf or several small siblings ([`share_packs`]).
    packs: Vec<TriPack>,
    /// Pack `i`'s first slot; its lane `j` is slot `pack_first[i] + j`.
    pack_first: Vec<u32>,
    /// The pack of each slot (for the per-hit lookups: point, normal).
    slot_pack: Vec<u32>,
}

// A leaf fills at most one pack.
const _: () = assert!(MAX_LEAF as usize <= LANES);

/// The tables a triangle BVH appends to while the accel is built.
#[derive(Default)]
struct Leaves {
    packs: Vec<TriPack>,
    pack_first: Vec<u32>,
    slot_pack: Vec<u32>,
    /// `order[slot]`: the input index of the triangle at `slot`.
    order: Vec<u32>,
}

impl Leaves {
    /// Builds a BVH over `tris` (`input(k)`: the input index of
    /// `tris[k]`), its slots and leaves appended after those already here.
    fn add(&mut self, tris: Vec<obvhs::triangle::Triangle>, input: impl Fn(u32) -> u32) -> Option<(WideBvh, u32)> {
        if tris.is_empty() {
            return None;
        }
        // No pre-splits: `primitive_indices` is then a permutation and each
        // slot holds exactly one triangle.
        // At most MAX_LEAF triangles per leaf; obvhs's SAH collapse picks
        // fewer where that is cheaper.
        let params = BvhBuildParams {
            max_prims_per_leaf: MAX_LEAF,
            ..BvhBuildParams::medium_build()
        };
        let bvh2 = build_bvh2_from_tris(&tris, params, &mut Duration::default());
        let (mut bvh, leaves) = WideBvh::from_bvh2(&bvh2);
        let (codes, packs) = share_packs(&leaves);
        let (slot_base, pack_base) = (self.order.len() as u32, self.packs.len() as u32);
        let order = &bvh2.primitive_indices;
        // Exact sizes: pushed one by one, the packs (the largest table)
        // would hold up to twice their bytes.
        self.packs.reserve_exact(packs.len());
        self.pack_first.reserve_exact(packs.len());
        self.order.reserve_exact(order.len());
        self.slot_pack.reserve_exact(order.len());
        // Slots in pack order, so each pack's lanes are consecutive slots.
        for (p, pack_leaves) in packs.iter().enumerate() {
            self.pack_first.push(self.order.len() as u32);
            let slots = pack_leaves.iter().flat_map(|&l| {
                let (first, count) = leaves[l];
                first..first + count
            });
            let mut tris_here = Vec::with_capacity(LANES);
            for s in slots {
                let t = &tris[order[s as usize] as usize];
                tris_here.push([t.v0.into(), t.v1.into(), t.v2.into()]);
                self.slot_pack.push(pack_base + p as u32);
                self.order.push(input(order[s as usize]));
            }
            self.packs.push(TriPack::new(tris_here.into_iter()));
        }
        debug_assert_eq!(self.order.len() - slot_base as usize, order.len());
        bvh.map_leaves(|leaf| codes[leaf as usize]);
        Some((bvh, pack_base))
    }

    /// The world's BVH over `n` triangles (`corners(i)`: triangle `i`'s):
    /// in one obvhs build up to [`BUILD_PART`] triangles, else in parts of
    /// that many, consecutive in Morton order of their centres (so each
    /// part is a compact region), each built alone and all joined under a
    /// tree over the parts' boxes. Must come first (its packs start at 0).
    /// `part`: [`BUILD_PART`] but in tests; `parts_done(done, total)`
    /// as each part is built.
    fn add_world(
        &mut self,
        (n, corners): (usize, impl Fn(u32) -> [Vec3; 3] + Sync),
        part: usize,
        parts_done: &dyn Fn(usize, usize),
    ) -> Option<WideBvh> {
        debug_assert!(self.packs.is_empty());
        let part_tris = |ids: &mut dyn Iterator<Item = u32>| obvhs_triangles(ids.map(&corners));
        let total = n.div_ceil(part).max(1);
        parts_done(0, total);
        if n <= part {
            let tree = self.add(part_tris(&mut (0..n as u32)), |k| k).map(|(bvh, _)| bvh);
            parts_done(1, 1);
            return tree;
        }
        let by_morton = morton_order(n, &corners);
        let mut parts = Vec::new();
        let mut boxes = Vec::new();
        for ids in by_morton.chunks(part) {
            let tris = part_tris(&mut ids.iter().copied());
            let mut b = Bounds::EMPTY;
            tris.iter()
                .flat_map(|t| [t.v0, t.v1, t.v2])
                .for_each(|v| b.grow(v.into()));
            boxes.push(Aabb::new(b.min.into(), b.max.into()));
            let (mut bvh, pack_base) = self.add(tris, |k| ids[k as usize])?;
            // Its leaves name packs from its own first: make them global.
            bvh.map_leaves(|code| code + (pack_base << LANE_BITS));
            parts.push(bvh);
            parts_done(parts.len(), total);
        }
        let params = BvhBuildParams {
            max_prims_per_leaf: 1,
            ..BvhBuildParams::medium_build()
        };
        let top = build_bvh2(&boxes, params, &mut Duration::default());
        Some(WideBvh::joined(&top, parts))
    }
}

/// Most triangles one obvhs build takes: its builder needs ≈ 270 bytes a
/// triangle at its peak (the 10 M-triangle scale scene: 2.7 GB, the
/// load's peak), so a larger world is built in parts ([`Leaves::add_world`]).
/// Parts of 2²⁰ keep that under 300 MB; the join adds one level of a tree
/// over the parts.
const BUILD_PART: usize = 1 << 20;

/// The triangles `0..n` sorted by the Morton code of their centres (10
/// bits an axis over the centres' box; ties keep input order).
fn morton_order(n: usize, corners: &(impl Fn(u32) -> [Vec3; 3] + Sync)) -> Vec<u32> {
    let centre = |i: u32| {
        let [a, b, c] = corners(i);
        (a + b + c) / 3.0
    };
    let (lo, hi) = (0..n as u32).into_par_iter().map(|i| (centre(i), centre(i))).reduce(
        || (Vec3::INFINITY, Vec3::NEG_INFINITY),
        |(a, b), (c, d)| (a.min(c), b.max(d)),
    );
    let scale = Vec3::splat(1023.0) / (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
    let mut keyed: Vec<(u32, u32)> = (0..n as u32)
        .into_par_iter()
        .map(|i| {
            let q = ((centre(i) - lo) * scale).clamp(Vec3::ZERO, Vec3::splat(1023.0));
            (morton3(q.x as u32, q.y as u32, q.z as u32), i)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Interleaves the low 10 bits of `x`, `y`, `z` (x lowest).
fn morton3(x: u32, y: u32, z: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0x3ff;
        v = (v | (v << 16)) & 0x0300_00ff;
        v = (v | (v << 8)) & 0x0300_f00f;
        v = (v | (v << 4)) & 0x030c_30c3;
        (v | (v << 2)) & 0x0924_9249
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

/// Packs for `leaves` (their `(first, count)` in the tree's leaf order):
/// each leaf's code (its pack `<< LANE_BITS` plus its first lane there)
/// and each pack's leaves in lane order. A 4-lane pack test costs the
/// same for one triangle as for four, and obvhs's leaves hold about two,
/// so the leaves of each run of eight — a wide node's siblings, mostly,
/// which a ray tends to visit together — share packs, largest first, each
/// in the first pack with room (first-fit decreasing).
fn share_packs(leaves: &[(u32, u32)]) -> (Vec<u32>, Vec<Vec<usize>>) {
    let mut codes = vec![0u32; leaves.len()];
    let mut packs: Vec<Vec<usize>> = Vec::new();
    for (run, chunk) in leaves.chunks(8).enumerate() {
        let mut by_size: Vec<usize> = (0..chunk.len()).map(|k| run * 8 + k).collect();
        by_size.sort_by_key(|&l| std::cmp::Reverse(leaves[l].1));
        let open = packs.len();
        let mut room: Vec<u32> = Vec::new();
        for l in by_size {
            let count = leaves[l].1;
            let k = match room.iter().position(|&r| r >= count) {
                Some(k) => k,
                None => {
                    room.push(LANES as u32);
                    packs.push(Vec::new());
                    room.len() - 1
                }
            };
            let first_lane = LANES as u32 - room[k];
            codes[l] = ((open + k) as u32) << LANE_BITS | first_lane;
            room[k] -= count;
            packs[open + k].push(l);
        }
    }
    (codes, packs)
}

/// obvhs's triangles: the only copy of the positions while a tree is
/// built (the packs are filled from them), the load's memory peak.
fn obvhs_triangles(triangles: impl IntoIterator<Item = [Vec3; 3]>) -> Vec<obvhs::triangle::Triangle> {
    triangles
        .into_iter()
        .map(|t| obvhs::triangle::Triangle {
            v0: t[0].into(),
            v1: t[1].into(),
            v2: t[2].into(),
        })
        .collect()
}

/// The world box of `mesh`'s object-space box placed by `p`.
fn placed_box(mesh: &[obvhs::triangle::Triangle], p: &Placement) -> Aabb {
    let mut b = Bounds::EMPTY;
    mesh.iter()
        .flat_map(|t| [t.v0, t.v1, t.v2])
        .for_each(|v| b.grow(v.into()));
    let placed = b.placed(p);
    Aabb::new(placed.min.into(), placed.max.into())
}

impl Accel {
    /// Builds the BVH over world-space triangles. Returns it with
    /// `order`, where `order[slot]` is the input index of the triangle now
    /// at `slot`.
    pub fn build(triangles: impl IntoIterator<Item = [Vec3; 3]>) -> (Accel, Vec<u32>) {
        let tris: Vec<[Vec3; 3]> = triangles.into_iter().collect();
        Accel::build_instanced(tris.len(), |i| tris[i as usize], Vec::new(), &[])
    }

    /// [`Accel::build`] with shared meshes: the world's `world_len`
    /// triangles (`world(i)`: triangle `i`'s corners), and `meshes[k]` in
    /// its object space, placed once per `(k, placement)` in `instances`.
    /// `order` indexes the world's triangles, then each mesh's, as one
    /// list.
    pub fn build_instanced(
        world_len: usize,
        world: impl Fn(u32) -> [Vec3; 3] + Sync,
        meshes: Vec<Vec<[Vec3; 3]>>,
        instances: &[(u32, Placement)],
    ) -> (Accel, Vec<u32>) {
        Accel::build_reporting((world_len, world, &|_, _| {}), meshes, instances)
    }

    /// [`Accel::build_instanced`] calling `parts_done(done, total)` as the
    /// world's tree is built (one step a part of 2²⁰ triangles).
    pub fn build_reporting(
        world: (usize, impl Fn(u32) -> [Vec3; 3] + Sync, &dyn Fn(usize, usize)),
        meshes: Vec<Vec<[Vec3; 3]>>,
        instances: &[(u32, Placement)],
    ) -> (Accel, Vec<u32>) {
        Accel::build_in_parts(world, meshes, instances, BUILD_PART)
    }

    /// [`Accel::build_reporting`], the world built in parts of `part`
    /// triangles when it has more.
    fn build_in_parts(
        (world_len, world, parts_done): (usize, impl Fn(u32) -> [Vec3; 3] + Sync, &dyn Fn(usize, usize)),
        meshes: Vec<Vec<[Vec3; 3]>>,
        instances: &[(u32, Placement)],
        part: usize,
    ) -> (Accel, Vec<u32>) {
        let mut leaves = Leaves::default();
        let mut input_base = world_len as u32;
        let world = leaves.add_world((world_len, world), part, parts_done);
        let mut shared = Vec::with_capacity(meshes.len());
        let mut boxes = Vec::new();
        let mut placed = Vec::new();
        for (k, mesh) in meshes.into_iter().enumerate() {
            let tris = obvhs_triangles(mesh);
            let n = tris.len() as u32;
            let uses: Vec<Placement> = instances.iter().filter(|i| i.0 as usize == k).map(|i| i.1).collect();
            // A mesh nothing places (or with no triangles) is not stored.
            if !uses.is_empty() && !tris.is_empty() {
                let mesh = shared.len() as u32;
                for placement in uses {
                    boxes.push(placed_box(&tris, &placement));
                    placed.push(Instance { mesh, placement });
                }
                let base = input_base;
                let (bvh, pack_base) = leaves
                    .add(tris, |k| base + k)
                    .expect("a mesh with triangles has a tree");
                shared.push(SharedMesh { bvh, pack_base });
            }
            input_base += n;
        }
        let (top, instances, top_first) = top_level(&boxes, placed);
        let Leaves {
            packs,
            pack_first,
            slot_pack,
            order,
        } = leaves;
        let accel = Accel {
            world,
            meshes: shared,
            top,
            instances,
            top_first,
            packs,
            pack_first,
            slot_pack,
        };
        accel.advise_huge_pages();
        (accel, order)
    }

    /// Every BVH: the world's, the top level over placed copies, each
    /// shared mesh's.
    fn trees(&self) -> impl Iterator<Item = &WideBvh> {
        self.world
            .iter()
            .chain(&self.top)
            .chain(self.meshes.iter().map(|m| &m.bvh))
    }

    /// Huge pages for the tables rays read at random: every tree's nodes
    /// and the packs (see [`huge_pages`]).
    fn advise_huge_pages(&self) {
        huge_pages::advise(&self.packs);
        self.trees().for_each(WideBvh::advise_huge_pages);
    }

    /// Stored triangles (a shared mesh counts once).
    pub fn len(&self) -> usize {
        self.slot_pack.len()
    }

    /// Placed copies of shared meshes.
    pub fn instance_count(&self) -> usize {
        self.instances.len()
    }

    /// Bytes held: nodes, triangle packs, the slot tables and instances.
    pub fn memory_bytes(&self) -> usize {
        self.trees().map(WideBvh::memory_bytes).sum::<usize>()
            + self.packs.capacity() * std::mem::size_of::<TriPack>()
            + (self.pack_first.capacity() + self.slot_pack.capacity() + self.top_first.capacity()) * 4
            + self.instances.capacity() * std::mem::size_of::<Instance>()
    }

    pub fn is_empty(&self) -> bool {
        self.slot_pack.is_empty()
    }

    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.intersect_where(ray, |_, _, _| true)
    }

    /// The closest hit that `accept(slot, b1, b2)` lets count (alpha-masked
    /// surfaces reject the hits their mask cuts away; traversal goes on
    /// behind them).
    #[inline(always)]
    pub fn intersect_where(&self, ray: &Ray, accept: impl Fn(u32, f32, f32) -> bool) -> Option<Hit> {
        let origin = Vec3A::from(ray.origin);
        let dir = Vec3A::from(ray.dir);
        if !traceable(origin, dir) {
            return None;
        }
        let mut closest = Closest {
            accel: self,
            pack_base: 0,
            instance: NO_INSTANCE,
            origin,
            dir,
            accept: &accept,
            best: None,
        };
        let mut t_max = ray.t_max;
        let box_ray = BoxRay::new(origin, dir);
        if let Some(bvh) = &self.world
            && let Some(t) = bvh.traverse(&self.packs, &box_ray, t_max, false, &mut closest)
        {
            t_max = t;
        }
        let Some(top) = &self.top else {
            return closest.best;
        };
        let mut placed = PlacedClosest {
            accel: self,
            origin,
            dir,
            accept: &accept,
            best: closest.best,
        };
        top.traverse(&self.top_first, &box_ray, t_max, false, &mut placed);
        placed.best
    }

    /// Any hit in `(0, t_max)` along `dir` from `origin`.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.occluded_where(origin, dir, t_max, |_, _, _| true)
    }

    /// Any hit in `(0, t_max)` that `accept(slot, b1, b2)` lets count.
    #[inline(always)]
    pub fn occluded_where(&self, origin: Vec3, dir: Vec3, t_max: f32, accept: impl Fn(u32, f32, f32) -> bool) -> bool {
        let origin = Vec3A::from(origin);
        let dir = Vec3A::from(dir);
        if !traceable(origin, dir) {
            return false;
        }
        let any = AnyHit {
            accel: self,
            pack_base: 0,
            origin,
            dir,
            accept: &accept,
        };
        let ray = BoxRay::new(origin, dir);
        if let Some(bvh) = &self.world
            && bvh.traverse(&self.packs, &ray, t_max, true, any).is_some()
        {
            return true;
        }
        let Some(top) = &self.top else {
            return false;
        };
        let placed = PlacedAnyHit {
            accel: self,
            origin,
            dir,
            accept: &accept,
        };
        top.traverse(&self.top_first, &ray, t_max, true, placed).is_some()
    }

    /// Triangle `prim` (a slot), in its BVH's space: world space for the
    /// world's own triangles (every light is one), object space for a
    /// shared mesh's.
    pub fn triangle(&self, prim: u32) -> Triangle {
        self.in_pack(self.slot_pack[prim as usize], prim)
    }

    /// The triangle `hit` hit, in world space, from the pack its test just
    /// read. Its vertex order is the stored one: under a mirroring
    /// placement its winding normal points inward ([`Placement::mirrors`]).
    pub fn hit_triangle(&self, hit: &Hit) -> Triangle {
        let tri = self.in_pack(hit.pack, hit.prim);
        match self.placement(hit.instance) {
            Some(p) => tri.placed(p),
            None => tri,
        }
    }

    /// Where placed copy `instance` of a shared mesh sits; `None` for
    /// [`NO_INSTANCE`].
    pub fn placement(&self, instance: u32) -> Option<&Placement> {
        self.instances.get(instance as usize).map(|i| &i.placement)
    }

    fn in_pack(&self, pack: u32, prim: u32) -> Triangle {
        let lane = prim - self.pack_first[pack as usize];
        let (v0, e1, e2) = self.packs[pack as usize].edges(lane as usize);
        Triangle { v0, e1, e2 }
    }

    /// [`Triangle::point`] of slot `prim`.
    pub fn point(&self, prim: u32, b1: f32, b2: f32) -> Vec3 {
        self.triangle(prim).point(b1, b2)
    }

    pub fn area(&self, prim: u32) -> f32 {
        self.triangle(prim).area()
    }

    pub fn vertices(&self, prim: u32) -> [Vec3; 3] {
        self.triangle(prim).vertices()
    }
}

/// A ray traversal can answer: finite origin and direction, and a
/// direction that is not zero (a NaN ray would enter every box: its slab
/// distances compare false). One mask for both finiteness tests: `x · 0`
/// is zero exactly for finite `x` and NaN otherwise (paid twice a path
/// vertex; the two tests apart took twice the instructions).
#[inline(always)]
fn traceable(origin: Vec3A, dir: Vec3A) -> bool {
    (origin * 0.0 + dir * 0.0).cmpeq(Vec3A::ZERO).all() && dir != Vec3A::ZERO
}

/// The top level: a BVH over the placed copies' boxes, one per leaf, and
/// the copies in its leaf order.
fn top_level(boxes: &[Aabb], placed: Vec<Instance>) -> (Option<WideBvh>, Vec<Instance>, Vec<u32>) {
    if placed.is_empty() {
        return (None, Vec::new(), Vec::new());
    }
    let params = BvhBuildParams {
        max_prims_per_leaf: 1,
        ..BvhBuildParams::medium_build()
    };
    let bvh2 = build_bvh2(boxes, params, &mut Duration::default());
    let (mut bvh, leaves) = WideBvh::from_bvh2(&bvh2);
    bvh.map_leaves(|leaf| leaf << LANE_BITS);
    let order = &bvh2.primitive_indices;
    let instances = order.iter().map(|&i| placed[i as usize]).collect();
    let top_first = leaves.iter().map(|&(first, _)| first).collect();
    (Some(bvh), instances, top_first)
}

/// The pack (in `accel.packs`, from the traversed BVH's first pack
/// `base`) and first lane of the leaf with code `code` (see
/// [`share_packs`]).
#[inline(always)]
fn pack_of(base: u32, code: u32) -> (u32, u32) {
    (base + (code >> LANE_BITS), code & ((1 << LANE_BITS) - 1))
}

/// The closest-hit leaf test: lanes nearest first, the first one
/// `accept` lets count is the leaf's hit.
struct Closest<'a, A> {
    accel: &'a Accel,
    /// The traversed BVH's first pack in `accel.packs`.
    pack_base: u32,
    instance: u32,
    origin: Vec3A,
    dir: Vec3A,
    accept: &'a A,
    best: Option<Hit>,
}

impl<A: Fn(u32, f32, f32) -> bool> LeafTest for &mut Closest<'_, A> {
    #[inline(always)]
    fn test(&mut self, code: u32, count: u32, t_max: f32) -> Option<f32> {
        let (pack, first_lane) = pack_of(self.pack_base, code);
        let hits = self.accel.packs[pack as usize].intersect(self.origin, self.dir, t_max, lanes(count) << first_lane);
        let mut mask = hits.mask;
        while let Some(lane) = hits.nearest(mask) {
            let slot = self.accel.pack_first[pack as usize] + lane as u32;
            let (t, b1, b2) = (hits.t[lane], hits.b1[lane], hits.b2[lane]);
            if (self.accept)(slot, b1, b2) {
                self.best = Some(Hit {
                    prim: slot,
                    t,
                    b1,
                    b2,
                    instance: self.instance,
                    pack,
                });
                return Some(t);
            }
            mask &= !(1 << lane);
        }
        None
    }
}

/// The closest-hit test of a top-level leaf: the ray moved into the
/// placed mesh's space (distances along it unchanged), its BVH traversed.
struct PlacedClosest<'a, A> {
    accel: &'a Accel,
    origin: Vec3A,
    dir: Vec3A,
    accept: &'a A,
    best: Option<Hit>,
}

impl<A: Fn(u32, f32, f32) -> bool> LeafTest for &mut PlacedClosest<'_, A> {
    fn test(&mut self, leaf: u32, count: u32, t_max: f32) -> Option<f32> {
        let accel = self.accel;
        let (mut t_max, mut found) = (t_max, None);
        let first = accel.top_first[(leaf >> LANE_BITS) as usize];
        for instance in first..first + count {
            let placed = &accel.instances[instance as usize];
            let mesh = &accel.meshes[placed.mesh as usize];
            let (origin, dir) = placed.placement.ray_to_object(self.origin, self.dir);
            let mut closest = Closest {
                accel,
                pack_base: mesh.pack_base,
                instance,
                origin,
                dir,
                accept: self.accept,
                best: None,
            };
            let packs = &accel.packs[mesh.pack_base as usize..];
            if let Some(t) = mesh
                .bvh
                .traverse(packs, &BoxRay::new(origin, dir), t_max, false, &mut closest)
            {
                (t_max, found, self.best) = (t, Some(t), closest.best);
            }
        }
        found
    }
}

/// The occlusion leaf test: any lane `accept` lets count.
struct AnyHit<'a, A> {
    accel: &'a Accel,
    pack_base: u32,
    origin: Vec3A,
    dir: Vec3A,
    accept: &'a A,
}

impl<A: Fn(u32, f32, f32) -> bool> LeafTest for AnyHit<'_, A> {
    #[inline(always)]
    fn test(&mut self, code: u32, count: u32, t_max: f32) -> Option<f32> {
        let (pack, first_lane) = pack_of(self.pack_base, code);
        let hits = self.accel.packs[pack as usize].intersect(self.origin, self.dir, t_max, lanes(count) << first_lane);
        let mut mask = hits.mask;
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let slot = self.accel.pack_first[pack as usize] + lane as u32;
            if (self.accept)(slot, hits.b1[lane], hits.b2[lane]) {
                return Some(hits.t[lane]);
            }
        }
        None
    }
}

/// The occlusion test of a top-level leaf (see [`PlacedClosest`]).
struct PlacedAnyHit<'a, A> {
    accel: &'a Accel,
    origin: Vec3A,
    dir: Vec3A,
    accept: &'a A,
}

impl<A: Fn(u32, f32, f32) -> bool> LeafTest for PlacedAnyHit<'_, A> {
    fn test(&mut self, leaf: u32, count: u32, t_max: f32) -> Option<f32> {
        let accel = self.accel;
        let first = accel.top_first[(leaf >> LANE_BITS) as usize];
        (first..first + count).find_map(|instance| {
            let placed = &accel.instances[instance as usize];
            let mesh = &accel.meshes[placed.mesh as usize];
            let (origin, dir) = placed.placement.ray_to_object(self.origin, self.dir);
            let any = AnyHit {
                accel,
                pack_base: mesh.pack_base,
                origin,
                dir,
                accept: self.accept,
            };
            let packs = &accel.packs[mesh.pack_base as usize..];
            mesh.bvh.traverse(packs, &BoxRay::new(origin, dir), t_max, true, any)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Every leaf gets lanes of its own in one pack, no pack holds more
    /// than four triangles, and small siblings share: first-fit
    /// decreasing packs 3 + 1 and 2 + 2.
    #[test]
    fn small_leaves_share_packs_without_overlapping() {
        let (codes, packs) = share_packs(&[(0, 3), (3, 2), (5, 1), (6, 2)]);
        assert_eq!(packs, vec![vec![0, 2], vec![1, 3]]);
        assert_eq!(codes, vec![0, 1 << LANE_BITS, 3, 1 << LANE_BITS | 2]);
        let mut rng = Rng::for_key(8, 0, 0);
        let mut first = 0;
        let leaves: Vec<(u32, u32)> = (0..1000)
            .map(|_| {
                let count = 1 + rng.next_u32() % 4;
                first += count;
                (first - count, count)
            })
            .collect();
        let (codes, packs) = share_packs(&leaves);
        let mut lanes_used = vec![0u32; packs.len()];
        for (l, &(_, count)) in leaves.iter().enumerate() {
            let (pack, lane) = ((codes[l] >> LANE_BITS) as usize, codes[l] & 3);
            let mine = lanes(count) << lane;
            assert!(mine <= 0b1111 && lanes_used[pack] & mine == 0, "leaf {l}");
            lanes_used[pack] |= mine;
            assert!(packs[pack].contains(&l));
        }
        // Each pack's leaves fill its lanes from 0 without gaps.
        for (p, ls) in packs.iter().enumerate() {
            let n: u32 = ls.iter().map(|&l| leaves[l].1).sum();
            assert_eq!(lanes_used[p], lanes(n));
        }
        assert!(packs.len() < leaves.len() * 3 / 4, "{} packs", packs.len());
    }

    /// The nearest triangle along the ray, one at a time in f64.
    fn brute(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> Option<(usize, f32)> {
        let f = |v: Vec3| glam::DVec3::new(v.x.into(), v.y.into(), v.z.into());
        let hit = |t: &[Vec3; 3]| {
            let (v0, e1, e2, o, d) = (f(t[0]), f(t[1] - t[0]), f(t[2] - t[0]), f(o), f(d));
            let (p, s) = (d.cross(e2), o - v0);
            let det = e1.dot(p);
            let (u, q) = (s.dot(p) / det, s.cross(e1));
            let (v, t) = (d.dot(q) / det, e2.dot(q) / det);
            (det != 0.0 && u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t as f32)
        };
        tris.iter()
            .enumerate()
            .filter_map(|(i, t)| Some((i, hit(t)?)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    #[test]
    fn closest_hit_matches_brute_force() {
        // One obvhs build, and the world built in parts of 37 (14 parts,
        // the last short) joined under a tree over them.
        for part in [BUILD_PART, 37] {
            closest_hits_match_brute_force(part);
        }
    }

    fn closest_hits_match_brute_force(part: usize) {
        let mut rng = Rng::for_key(42, 0, 0);
        let mut tris = Vec::new();
        for _ in 0..500 {
            let c = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0;
            let a = c + Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
            let b = c + Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
            tris.push([c, a, b]);
        }
        let steps = std::cell::RefCell::new(Vec::new());
        let record = |done, total| steps.borrow_mut().push((done, total));
        let world = (tris.len(), |i: u32| tris[i as usize], &record as &dyn Fn(usize, usize));
        let (accel, order) = Accel::build_in_parts(world, Vec::new(), &[], part);
        let parts = tris.len().div_ceil(part);
        let want: Vec<(usize, usize)> = match parts {
            1 => vec![(0, 1), (1, 1)],
            _ => (0..=parts).map(|k| (k, parts)).collect(),
        };
        assert_eq!(*steps.borrow(), want, "one step a part");
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(
            sorted,
            (0..tris.len() as u32).collect::<Vec<_>>(),
            "order is a permutation"
        );
        for slot in 0..tris.len() as u32 {
            assert_eq!(accel.vertices(slot), tris[order[slot as usize] as usize], "slot {slot}");
        }
        for _ in 0..2000 {
            let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 1.0;
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let got = accel.intersect(&Ray::new(o, d));
            let want = brute(&tris, o, d);
            match (got, want) {
                (None, None) => {}
                (Some(h), Some((i, t))) => {
                    assert!((h.t - t).abs() <= 1e-4 * t.max(1.0));
                    // Same triangle unless two are hit at the same distance.
                    if order[h.prim as usize] as usize != i {
                        assert!((h.t - t).abs() < 1e-5);
                    }
                    assert!(accel.occluded(o, d, t * 1.001));
                    assert!(!accel.occluded(o, d, t * 0.999));
                }
                (g, w) => panic!("bvh {g:?} vs brute {w:?}"),
            }
        }
    }

    /// `n` small random triangles around `c`.
    fn blob(rng: &mut Rng, n: usize, c: Vec3, size: f32) -> Vec<[Vec3; 3]> {
        let v = |rng: &mut Rng| c + Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * size;
        (0..n)
            .map(|_| {
                let a = v(rng);
                let jitter = |rng: &mut Rng| a + (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5);
                [a, jitter(rng), jitter(rng)]
            })
            .collect()
    }

    /// Two levels against one: every hit and occlusion of the instanced
    /// BVH is the brute-force answer over the placed copies written out,
    /// under translations, rotations, non-uniform scales and a mirror.
    #[test]
    fn placed_meshes_hit_as_their_copies_written_out() {
        use glam::{Mat4, Quat};
        let mut rng = Rng::for_key(7, 0, 0);
        let world = blob(&mut rng, 150, Vec3::splat(4.0), 6.0);
        let meshes = vec![
            blob(&mut rng, 80, Vec3::ZERO, 2.0),
            blob(&mut rng, 40, Vec3::ONE, 1.0),
            blob(&mut rng, 10, Vec3::ZERO, 1.0), // placed by nothing
        ];
        let at = |s: Vec3, angle: f32, t: Vec3| {
            let m = Mat4::from_scale_rotation_translation(s, Quat::from_rotation_y(angle), t);
            Placement::new(m).unwrap()
        };
        let instances = [
            (0u32, at(Vec3::ONE, 0.0, Vec3::new(1.0, 1.0, 1.0))),
            (0, at(Vec3::new(-1.5, 0.7, 2.0), 0.9, Vec3::new(6.0, 2.0, 3.0))),
            (1, at(Vec3::splat(3.0), -0.4, Vec3::new(2.0, 7.0, 6.0))),
            (0, at(Vec3::splat(0.25), 2.0, Vec3::new(8.0, 8.0, 8.0))),
        ];
        let mut flat = world.clone();
        for (k, p) in &instances {
            flat.extend(meshes[*k as usize].iter().map(|t| t.map(|v| p.point(v))));
        }
        let (accel, order) = Accel::build_instanced(world.len(), |i| world[i as usize], meshes, &instances[..]);
        assert_eq!(accel.len(), 150 + 80 + 40, "the unplaced mesh is not stored");
        assert_eq!(order.len(), accel.len());
        assert_eq!(accel.instance_count(), 4);
        let mut placed_hits = 0;
        for _ in 0..3000 {
            let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 1.0;
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let got = accel.intersect(&Ray::new(o, d));
            match (got, brute(&flat, o, d)) {
                (None, None) => {}
                (Some(h), Some((_, t))) => {
                    assert!((h.t - t).abs() <= 1e-4 * t.max(1.0), "{} vs {t}", h.t);
                    let p = accel.hit_triangle(&h).point(h.b1, h.b2);
                    assert!((p - (o + t * d)).length() < 1e-3, "{p} vs {}", o + t * d);
                    placed_hits += usize::from(h.instance != NO_INSTANCE);
                    assert!(accel.occluded(o, d, t * 1.001));
                    assert!(!accel.occluded(o, d, t * 0.999));
                }
                (g, w) => panic!("bvh {g:?} vs brute {w:?}"),
            }
        }
        assert!(placed_hits > 50, "{placed_hits} hits on placed copies");
    }

    #[test]
    fn one_placed_mesh_alone_is_hit() {
        let tri = vec![[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let p = Placement::new(glam::Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0))).unwrap();
        let (accel, _) = Accel::build_instanced(0, |_| unreachable!(), vec![tri], &[(0, p)]);
        let hit = accel.intersect(&Ray::new(Vec3::new(0.2, 0.2, 0.0), -Vec3::Z)).unwrap();
        assert!((hit.t - 2.0).abs() < 1e-6 && hit.instance == 0);
        assert!(accel.occluded(Vec3::new(0.2, 0.2, 0.0), -Vec3::Z, 3.0));
        assert!(!accel.occluded(Vec3::new(0.2, 0.2, 0.0), -Vec3::Z, 1.9));
    }

    #[test]
    fn rays_with_negative_zero_components_hit_a_flat_scene() {
        // One quad in z = 0: every node box is flat in z.
        let quad = vec![
            [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)],
            [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        ];
        let (accel, _) = Accel::build(quad);
        let o = Vec3::new(0.25, 0.5, 1.0);
        for d in [-Vec3::Z, Vec3::new(0.0, 0.0, -1.0), Vec3::new(-0.0, 0.0, -1.0)] {
            let hit = accel.intersect(&Ray::new(o, d));
            assert!(hit.is_some_and(|h| (h.t - 1.0).abs() < 1e-6), "{d:?}");
            assert!(accel.occluded(o, d, 2.0), "{d:?}");
        }
        assert!(accel.intersect(&Ray::new(-o, Vec3::Z)).is_none());
    }

    /// Rays with a NaN or infinite component, or no direction, are
    /// refused before traversal (which a NaN ray would walk whole), by the
    /// one-mask test that means "every component finite, direction not
    /// zero"; every other ray is traced.
    #[test]
    fn only_finite_rays_with_a_direction_are_traced() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            1e-38,
            3e38,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut rng = Rng::for_key(31, 0, 0);
        let mut pick = || values[(rng.uniform() * values.len() as f32) as usize];
        for _ in 0..20_000 {
            let o = Vec3A::new(pick(), pick(), pick());
            let d = Vec3A::new(pick(), pick(), pick());
            let want = o.is_finite() && d.is_finite() && d != Vec3A::ZERO;
            assert_eq!(traceable(o, d), want, "{o} {d}");
        }
        // A floor the refused rays would otherwise reach.
        let floor = [[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 0.0, 1.0]].map(Vec3::from);
        let (accel, _) = Accel::build([floor]);
        let up = Vec3::new(0.0, 1.0, 0.0);
        assert!(accel.intersect(&Ray::new(up, -Vec3::Y)).is_some());
        for (o, d) in [
            (up, Vec3::ZERO),
            (up, Vec3::new(f32::NAN, -1.0, 0.0)),
            (Vec3::new(0.0, 1.0, f32::INFINITY), -Vec3::Y),
        ] {
            assert!(accel.intersect(&Ray::new(o, d)).is_none(), "{o} {d}");
            assert!(!accel.occluded(o, d, 2.0), "{o} {d}");
        }
    }

    #[test]
    fn empty_scene_never_hits() {
        let (accel, _) = Accel::build(Vec::new());
        assert!(accel.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).is_none());
        assert!(!accel.occluded(Vec3::ZERO, Vec3::X, 1.0));
    }
}
