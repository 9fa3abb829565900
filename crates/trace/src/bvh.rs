//! The hierarchy: one eight-wide tree per time segment, and its traversal.

use crate::build::{self, Aabb, LEAF, LinearBounds, NONE, WIDTH, Wide};
use crate::ray::{BoxRay, Crossing, Packet, Watertight, packet_triangle};
use crate::{Hit, MotionTriangles, Ray};
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// A static eight-wide node: the children's boxes as two groups of four planes
/// `[lo_x, lo_y, lo_z, hi_x, hi_y, hi_z]`, child `i` in lane `i % 4` of group
/// `i / 4`. Aligned to a cache line (a node is seven).
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
struct Node {
    planes: [[Vec4; 6]; 2],
    children: [u32; WIDTH],
}

/// The motion tree: one topology for the whole shutter, whose nodes keep their
/// children's boxes and whose packets keep their triangles at every world key. A ray
/// in segment `s` lerps keys `s` and `s + 1` (neighbouring segments share their key,
/// so this holds a box and a vertex once per key, not twice per segment).
#[derive(Debug)]
struct KeyedTree {
    keys: usize,
    /// Per node, its children (references as in [`Node`]).
    children: Vec<[u32; WIDTH]>,
    /// Per node and key (`[node * keys + k]`), the children's boxes laid out as
    /// [`Node::planes`].
    planes: Vec<[[Vec4; 6]; 2]>,
    root: u32,
    /// As [`Tree::ids`].
    ids: Vec<u32>,
    /// Per packet and key (`[packet * keys + k]`), its triangles.
    packets: Vec<Packet>,
    depth: u32,
}

impl KeyedTree {
    fn bytes(&self) -> usize {
        self.children.capacity() * size_of::<[u32; WIDTH]>()
            + self.planes.capacity() * size_of::<[[Vec4; 6]; 2]>()
            + self.ids.capacity() * size_of::<u32>()
            + self.packets.capacity() * size_of::<Packet>()
    }
}

/// One tree. A leaf is one packet of up to four triangles; lane `i` of packet `p`
/// is triangle `ids[4 p + i]` (`u32::MAX` in unused lanes).
#[derive(Debug)]
struct Tree<N, L> {
    nodes: Vec<N>,
    root: u32,
    ids: Vec<u32>,
    leaves: Vec<L>,
    depth: u32,
}

impl<N, L> Tree<N, L> {
    fn bytes(&self) -> usize {
        self.nodes.capacity() * size_of::<N>()
            + self.ids.capacity() * size_of::<u32>()
            + self.leaves.capacity() * size_of::<L>()
    }
}

#[derive(Debug)]
enum Trees {
    /// One key: an ordinary tree with plain boxes and the vertices in leaf order.
    Static(Tree<Node, Packet>),
    /// Several keys: one tree with boxes and vertices per key.
    Motion(KeyedTree),
}

/// A bounding volume hierarchy over [`MotionTriangles`] for shadow and visibility
/// rays at any moment of the shutter. See the [crate documentation](crate).
///
/// Immutable once built, so it is `Sync`: any number of threads may query it.
#[derive(Debug)]
pub struct Bvh {
    geometry: MotionTriangles,
    trees: Trees,
}

/// Relative widening of stored boxes: covers the rounding of lerping a box and of
/// lerping a vertex (a few ulps each) with a wide margin.
const PAD: f32 = 1e-6;

impl Bvh {
    /// Builds the trees, the segments' trees in parallel and each tree's large
    /// subtrees in parallel (rayon). Triangles that are not finite at every key are
    /// left out.
    #[must_use]
    pub fn build(geometry: MotionTriangles) -> Self {
        // With several keys: one topology, built over the boxes at the middle key
        // (the shutter's centre for an odd key count), with its boxes at every key:
        // a build costs a binned SAH sweep per level, the boxes one pass per key;
        // triangles that are near at the middle of the shutter stay near over it,
        // so the boxes stay tight. (Built over the middle segment's moving boxes
        // instead, the `trace` bench's motion build took 20.4-20.8 ms against
        // 17.9-18.1 and traced no faster: 1.50-1.52 M rays/s against 1.54 from
        // scattered pixels, 2.50 either way in bucket order.)
        let topology = middle_topology(&geometry);
        let trees = if geometry.key_count() == 1 {
            Trees::Static(static_tree(&geometry, topology))
        } else {
            Trees::Motion(keyed_tree(&geometry, topology))
        };
        Self { geometry, trees }
    }

    /// One tree per key of `geometry`, for rays at exactly those moments: ordinary
    /// trees (a ray's time is ignored), all of one topology, built over the middle
    /// key's boxes, each with its own key's boxes and vertices. Cheaper to build
    /// than a tree per key (one binned SAH build, then a pass per key), as cheap
    /// per ray as one: the same answers as [`Bvh::build`] of each key alone.
    /// Triangles that are not finite at every key are left out of all of them.
    ///
    /// # Errors
    /// None in practice: each key's geometry is `geometry`'s, which is valid; the
    /// check is [`MotionTriangles::new`]'s.
    pub fn build_moments(geometry: &MotionTriangles) -> Result<Vec<Self>, crate::TraceError> {
        let (v, p) = (geometry.vertex_count(), geometry.positions());
        moment_trees(geometry, middle_topology(geometry))
            .into_iter()
            .enumerate()
            .map(|(k, tree)| {
                let positions = p[k * v..(k + 1) * v].to_vec();
                let geometry = MotionTriangles::new(1, v, positions, geometry.triangles().to_vec())?;
                Ok(Self { geometry, trees: Trees::Static(tree) })
            })
            .collect()
    }

    /// The geometry the hierarchy was built over.
    #[must_use]
    pub fn geometry(&self) -> &MotionTriangles {
        &self.geometry
    }

    /// Heap bytes held, geometry included.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.geometry.bytes()
            + match &self.trees {
                Trees::Static(t) => t.bytes(),
                Trees::Motion(t) => t.bytes(),
            }
    }

    /// The triangles the tree holds, in the order of its leaves (depth first): an
    /// order in which consecutive triangles are near one another, so rays leaving
    /// from them in this order cross mostly the same nodes.
    pub fn leaf_order(&self) -> impl Iterator<Item = u32> + '_ {
        let ids = match &self.trees {
            Trees::Static(t) => &t.ids,
            Trees::Motion(t) => &t.ids,
        };
        ids.iter().copied().filter(|&id| id != u32::MAX)
    }

    /// The deepest tree's depth in eight-wide levels (0 when there is nothing to
    /// hit, 1 for a lone leaf).
    #[must_use]
    pub fn depth(&self) -> usize {
        match &self.trees {
            Trees::Static(t) => t.depth as usize,
            Trees::Motion(t) => t.depth as usize,
        }
    }

    /// True when any triangle, as it is at `ray.time`, crosses the ray with
    /// `t_min < t < t_max`.
    #[must_use]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.query::<true>(ray, |_, _| true).is_some()
    }

    /// [`occluded`](Self::occluded), not counting triangle `triangle`.
    #[must_use]
    pub fn occluded_ignoring(&self, ray: &Ray, triangle: u32) -> bool {
        self.query::<true>(ray, |id, _| id != triangle).is_some()
    }

    /// [`occluded`](Self::occluded), counting only the crossings that `blocks`
    /// accepts: it is asked with the triangle id and the crossing's barycentrics
    /// (of the triangle's vertices 0, 1, 2), and may be asked about any crossing in
    /// the ray's interval, in no particular order (an any-hit filter: cutouts).
    #[must_use]
    pub fn occluded_where(&self, ray: &Ray, blocks: impl Fn(u32, Vec3) -> bool) -> bool {
        self.query::<true>(ray, |id, c: &Crossing| blocks(id, c.barycentrics())).is_some()
    }

    /// The nearest crossing with `t_min < t < t_max`, against the triangles as they
    /// are at `ray.time`.
    #[must_use]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let (triangle, c) = self.query::<false>(ray, |_, _| true)?;
        Some(Hit { t: c.t, triangle, barycentrics: c.barycentrics() })
    }

    fn query<const ANY: bool>(&self, ray: &Ray, accept: impl Fn(u32, &Crossing) -> bool) -> Option<(u32, Crossing)> {
        if ray.t_min.partial_cmp(&ray.t_max) != Some(std::cmp::Ordering::Less) {
            return None;
        }
        let mut q =
            Query { watertight: Watertight::new(ray)?, boxes: BoxRay::new(ray), t_min: ray.t_min, t_max: ray.t_max };
        match &self.trees {
            Trees::Static(t) => {
                let slot = traverse::<_, ANY>(
                    t.root,
                    |n| t.nodes.get(n).map(|n| (n.planes, n.children)),
                    t.leaves.as_slice(),
                    |s, c| t.ids.get(s).is_some_and(|&id| accept(id, c)),
                    &mut q,
                );
                slot.and_then(|(s, c)| Some((*t.ids.get(s)?, c)))
            }
            Trees::Motion(t) => {
                let (segment, f) = self.geometry.segment_at(ray.time);
                let f4 = Vec4::splat(f);
                let k = t.keys;
                let slot = traverse::<_, ANY>(
                    t.root,
                    |n| {
                        let children = t.children.get(n)?;
                        let (a, b) = (t.planes.get(n * k + segment)?, t.planes.get(n * k + segment + 1)?);
                        Some((lerp(a, b, f4), *children))
                    },
                    &Keyed { packets: &t.packets, keys: k, segment, f: f4 },
                    |s, c| t.ids.get(s).is_some_and(|&id| accept(id, c)),
                    &mut q,
                );
                slot.and_then(|(s, c)| Some((*t.ids.get(s)?, c)))
            }
        }
    }
}

/// A tree before its nodes are laid out: eight-wide nodes, the root reference,
/// the depth and the triangle ids in leaf order.
struct Collapsed {
    wide: Vec<Wide>,
    root: u32,
    depth: u32,
    ids: Vec<u32>,
}

/// The topology of `geometry`'s trees: built over the triangles finite at every
/// key, with their boxes at the middle key (the only one of a static geometry).
fn middle_topology(geometry: &MotionTriangles) -> Collapsed {
    let count = geometry.triangle_count() as u32;
    let valid: Vec<u32> = (0..count).into_par_iter().filter(|&i| geometry.is_finite(i)).collect();
    let (v, p, middle) = (geometry.vertex_count(), geometry.positions(), geometry.key_count() / 2);
    let prims: Vec<LinearBounds> = geometry
        .triangles()
        .par_iter()
        .map(|t| {
            let b = Aabb::of(&t.map(|i| p[middle * v + i as usize]));
            LinearBounds { start: b, end: b }
        })
        .collect();
    build_tree(&prims, valid)
}

/// Builds one tree over the triangles `ids` with bounds `prims[id]`.
fn build_tree(prims: &[LinearBounds], mut ids: Vec<u32>) -> Collapsed {
    if ids.is_empty() {
        return Collapsed { wide: Vec::new(), root: NONE, depth: 0, ids };
    }
    let binary = build::build(prims, &mut ids, 0, 0);
    collapsed(&binary, ids)
}

fn collapsed(binary: &build::Binary, ids: Vec<u32>) -> Collapsed {
    let mut wide = Vec::new();
    let (root, depth) = build::collapse(binary, &mut wide);
    Collapsed { wide, root, depth, ids }
}

/// Gives every leaf a packet, in depth-first order, and rewrites leaf references
/// to `LEAF | packet << 3 | (count - 1)`. Returns each packet's range of `ids`.
fn packets(c: &mut Collapsed) -> Vec<(usize, usize)> {
    let mut ranges = Vec::new();
    let mut assign = |r: &mut u32| {
        if *r != NONE && *r & LEAF != 0 {
            let start = ((*r & !LEAF) >> 3) as usize;
            let count = (*r & 7) as usize + 1;
            *r = LEAF | ((ranges.len() as u32) << 3) | (*r & 7);
            ranges.push((start, count));
        }
    };
    assign(&mut c.root);
    for w in &mut c.wide {
        for r in &mut w.children {
            assign(r);
        }
    }
    ranges
}

/// Lane ids of the packets: `u32::MAX` in unused lanes.
fn lane_ids(ids: &[u32], ranges: &[(usize, usize)]) -> Vec<u32> {
    ranges
        .iter()
        .flat_map(|&(start, count)| (0..4).map(move |i| if i < count { ids[start + i] } else { u32::MAX }))
        .collect()
}

/// The packet of triangles `ids[start..start + count]` at key `key`.
fn packet(geometry: &MotionTriangles, ids: &[u32], (start, count): (usize, usize), key: usize) -> Packet {
    let p = geometry.positions();
    let base = key * geometry.vertex_count();
    let mut out = [[Vec4::ZERO; 3]; 3];
    for (lane, &id) in ids[start..start + count].iter().enumerate() {
        let t = geometry.triangles()[id as usize];
        for (v, &index) in t.iter().enumerate() {
            let q = p[base + index as usize];
            for axis in 0..3 {
                out[v][axis][lane] = q[axis];
            }
        }
    }
    out
}

/// The box of the first `count` triangles of packet `p`.
fn packet_box(p: &Packet, count: usize) -> Aabb {
    let mut b = Aabb::EMPTY;
    for [x, y, z] in p.map(|c| c.map(|v| v.to_array())) {
        for ((x, y), z) in x.into_iter().zip(y).zip(z).take(count) {
            b = b.grow(Vec3::new(x, y, z));
        }
    }
    b
}

fn static_tree(geometry: &MotionTriangles, mut c: Collapsed) -> Tree<Node, Packet> {
    let ranges = packets(&mut c);
    let nodes = c
        .wide
        .par_iter()
        .map(|w| {
            let boxes = w.bounds.map(|b| b.map_or(Aabb::EMPTY, |b| b.start));
            Node { planes: lay_out(&boxes, &boxes.map(padding), &w.children), children: w.children }
        })
        .collect();
    let leaves = ranges.par_iter().map(|&r| packet(geometry, &c.ids, r, 0)).collect();
    Tree { nodes, root: c.root, ids: lane_ids(&c.ids, &ranges), leaves, depth: c.depth }
}

/// Per node of `c`, per child: its box, a leaf's `leaf_box(leaf index)` and a
/// node's the union of its children's. Children come after their parent
/// (depth-first order), so a backward pass finds every child's box first.
fn child_boxes(c: &Collapsed, leaf_box: impl Fn(usize) -> Aabb) -> Vec<[Aabb; WIDTH]> {
    let nodes = c.wide.len();
    let mut boxes = vec![[Aabb::EMPTY; WIDTH]; nodes];
    for n in (0..nodes).rev() {
        for (slot, &r) in c.wide[n].children.iter().enumerate() {
            boxes[n][slot] = if r == NONE {
                Aabb::EMPTY
            } else if r & LEAF != 0 {
                leaf_box(((r & !LEAF) >> 3) as usize)
            } else {
                boxes[r as usize].iter().fold(Aabb::EMPTY, |b, &c| b.union(c))
            };
        }
    }
    boxes
}

/// Static trees of collapsed topology `c`, one per key of `geometry`: each with the
/// key's packets and every child's box at that key (a leaf's from its packet, a
/// node's from its children's).
fn moment_trees(geometry: &MotionTriangles, mut c: Collapsed) -> Vec<Tree<Node, Packet>> {
    let ranges = packets(&mut c);
    let ids = lane_ids(&c.ids, &ranges);
    let nodes = c.wide.len();
    (0..geometry.key_count())
        .into_par_iter()
        .map(|k| {
            let leaves: Vec<Packet> = ranges.par_iter().map(|&r| packet(geometry, &c.ids, r, k)).collect();
            let boxes = child_boxes(&c, |leaf| packet_box(&leaves[leaf], ranges[leaf].1));
            let nodes = (0..nodes)
                .map(|n| {
                    let children = c.wide[n].children;
                    Node { planes: lay_out(&boxes[n], &boxes[n].map(padding), &children), children }
                })
                .collect();
            Tree { nodes, root: c.root, ids: ids.clone(), leaves, depth: c.depth }
        })
        .collect()
}

/// The motion tree of collapsed topology `c`: every child box recomputed at every key
/// from the triangles below it (a leaf's from its triangles, a node's from its
/// children's), and padded by the largest magnitude it reaches over the keys, so that
/// a box lerped anywhere in a segment holds the lerped triangles.
fn keyed_tree(geometry: &MotionTriangles, mut c: Collapsed) -> KeyedTree {
    let ranges = packets(&mut c);
    let keys = geometry.key_count();
    let nodes = c.wide.len();
    // The packets at every key, in parallel (gathering their vertices from all over
    // the positions was most of this function's time); each leaf's box comes from
    // its packet.
    let (packets, packet_boxes): (Vec<Packet>, Vec<Aabb>) = (0..ranges.len() * keys)
        .into_par_iter()
        .map(|i| {
            let (range, k) = (ranges[i / keys], i % keys);
            let p = packet(geometry, &c.ids, range, k);
            (p, packet_box(&p, range.1))
        })
        .unzip();
    // Per key, per node, per child: its box.
    let boxes: Vec<Vec<[Aabb; WIDTH]>> =
        (0..keys).into_par_iter().map(|k| child_boxes(&c, |leaf| packet_boxes[leaf * keys + k])).collect();
    // Per node, each child's padding over every key: a segment's lerp rounds by the
    // larger of its two ends.
    let magnitudes: Vec<[Vec3; WIDTH]> = (0..nodes)
        .into_par_iter()
        .map(|n| std::array::from_fn(|slot| boxes.iter().map(|b| padding(b[n][slot])).fold(Vec3::ZERO, Vec3::max)))
        .collect();
    let planes = (0..nodes * keys)
        .into_par_iter()
        .map(|i| {
            let (n, k) = (i / keys, i % keys);
            lay_out(&boxes[k][n], &magnitudes[n], &c.wide[n].children)
        })
        .collect();
    KeyedTree {
        keys,
        children: c.wide.iter().map(|w| w.children).collect(),
        planes,
        root: c.root,
        ids: lane_ids(&c.ids, &ranges),
        packets,
        depth: c.depth,
    }
}

/// The padding of box `b`: [`PAD`] of its largest coordinate per axis.
fn padding(b: Aabb) -> Vec3 {
    b.lo.abs().max(b.hi.abs()) * PAD + f32::MIN_POSITIVE
}

/// A wide node's child `boxes` at one key as planes (laid out as [`Node::planes`]),
/// padded by `magnitude`; empty slots (`children` [`NONE`]) get a box no ray enters
/// (`lo = MAX`, `hi = -MAX`: finite, so lerping it stays put).
fn lay_out(boxes: &[Aabb; WIDTH], magnitude: &[Vec3; WIDTH], children: &[u32; WIDTH]) -> [[Vec4; 6]; 2] {
    let mut planes = [[f32::MAX, f32::MAX, f32::MAX, -f32::MAX, -f32::MAX, -f32::MAX]; WIDTH];
    for (i, (b, m)) in boxes.iter().zip(magnitude).enumerate() {
        if children[i] == NONE {
            continue;
        }
        // Clamped: a plane must stay finite, or lerping it would give NaN.
        let limit = Vec3::splat(f32::MAX);
        let (lo, hi) = ((b.lo - *m).max(-limit), (b.hi + *m).min(limit));
        for axis in 0..3 {
            planes[i][axis] = lo[axis];
            planes[i][axis + 3] = hi[axis];
        }
    }
    // Child `i`'s plane `p` is lane `i % 4` of `planes[i / 4][p]`.
    std::array::from_fn(|h| std::array::from_fn(|p| Vec4::from_array(std::array::from_fn(|l| planes[4 * h + l][p]))))
}

/// Leaf packets at the ray's time.
trait Leaves {
    /// `f` of packet `index`, `None` for an index out of range.
    fn with<R>(&self, index: usize, f: impl FnOnce(&Packet) -> R) -> Option<R>;
}

impl Leaves for [Packet] {
    #[inline(always)]
    fn with<R>(&self, index: usize, f: impl FnOnce(&Packet) -> R) -> Option<R> {
        self.get(index).map(f)
    }
}

/// A motion tree's packets at fraction `f` of segment `segment`: lerped between
/// the segment's two keys.
struct Keyed<'a> {
    packets: &'a [Packet],
    keys: usize,
    segment: usize,
    f: Vec4,
}

impl Leaves for Keyed<'_> {
    #[inline(always)]
    fn with<R>(&self, index: usize, f: impl FnOnce(&Packet) -> R) -> Option<R> {
        let at = index * self.keys + self.segment;
        let (a, b) = (self.packets.get(at)?, self.packets.get(at + 1)?);
        Some(f(&lerp(a, b, self.f)))
    }
}

/// `a + (b - a) * f`, lane by lane: a node's planes or a packet's vertices at a
/// fraction of a segment, with the arithmetic of [`MotionTriangles::triangle_at`]'s
/// lerp (so a packet holds exactly the triangles the shading points lie on). Plain
/// loops, not nested `array::from_fn`: in the `trace` bench's build the compiler
/// left those closures as calls in the traversal loop (30% of a motion query's
/// samples in `perf`).
#[inline(always)]
fn lerp<const A: usize, const B: usize>(a: &[[Vec4; B]; A], b: &[[Vec4; B]; A], f: Vec4) -> [[Vec4; B]; A] {
    let mut out = *a;
    for (o, b) in out.iter_mut().zip(b) {
        for (o, b) in o.iter_mut().zip(b) {
            *o += (*b - *o) * f;
        }
    }
    out
}

/// A ray being traced: the triangle test, the box test and the live interval.
struct Query {
    watertight: Watertight,
    boxes: BoxRay,
    t_min: f32,
    t_max: f32,
}

/// Entries kept in place on the call stack (enough for an eight-wide tree of
/// depth 9, seven entries a level); deeper trees spill into a `Vec`, so a
/// traversal never drops a subtree however deep the tree is.
const STACK: usize = 64;

/// A traversal stack: a fixed array, then a growable spill.
struct Stack {
    items: [(u32, f32); STACK],
    len: usize,
    spill: Vec<(u32, f32)>,
}

impl Stack {
    #[inline(always)]
    fn new() -> Self {
        Self { items: [(0, 0.0); STACK], len: 0, spill: Vec::new() }
    }

    #[inline(always)]
    fn push(&mut self, entry: (u32, f32)) {
        if self.len < STACK {
            self.items[self.len] = entry;
            self.len += 1;
        } else {
            self.spill.push(entry);
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        if let Some(e) = self.spill.pop() {
            return Some(e);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.items[self.len])
    }
}

/// Walks one tree nearest child first. `ANY`: returns the first accepted crossing;
/// otherwise the nearest. `node(n)` gives a node's planes (at the ray's time) and
/// children, `triangle(slot)` a leaf slot's vertices at the ray's time.
#[inline(always)]
fn traverse<L: Leaves + ?Sized, const ANY: bool>(
    root: u32,
    node: impl Fn(usize) -> Option<([[Vec4; 6]; 2], [u32; WIDTH])>,
    leaves: &L,
    accept: impl Fn(usize, &Crossing) -> bool,
    q: &mut Query,
) -> Option<(usize, Crossing)> {
    if root == NONE {
        return None;
    }
    let mut best: Option<(usize, Crossing)> = None;
    let mut stack = Stack::new();
    let mut current = root;
    loop {
        if current & LEAF != 0 {
            let index = ((current & !LEAF) >> 3) as usize;
            let lanes = (2u32 << (current & 7)) - 1;
            // Lanes in order, each decided where it is found (copying the packet's
            // crossings out as an array of options was a tenth of a motion query's
            // samples in `perf`, stores waiting on stores).
            let (t_min, t_max) = (q.t_min, q.t_max);
            let found = leaves.with(index, |p| {
                let c = q.watertight.test4(p, lanes, t_min, t_max);
                // Lanes on an edge in single precision (`exact`): the scalar test
                // decides them in double precision.
                let mut todo = c.mask | c.exact;
                while todo != 0 {
                    let lane = todo.trailing_zeros() as usize;
                    todo &= todo - 1;
                    let crossing = if c.exact >> lane & 1 != 0 {
                        q.watertight.test(packet_triangle(p, lane), t_min, t_max)
                    } else {
                        Some(c.lane(lane))
                    };
                    let Some(crossing) = crossing else { continue };
                    let slot = 4 * index + lane;
                    if !accept(slot, &crossing) {
                        continue;
                    }
                    if ANY {
                        return Some((slot, crossing));
                    }
                    // Lanes were tested against the interval before this packet.
                    if crossing.t < q.t_max {
                        q.t_max = crossing.t;
                        q.boxes.t_max = Vec4::splat(crossing.t);
                        best = Some((slot, crossing));
                    }
                }
                None
            });
            if let Some(Some(hit)) = found {
                return Some(hit);
            }
        } else if let Some((planes, children)) = node(current as usize) {
            let (low, near_low) = q.boxes.test4(&planes[0]);
            let (high, near_high) = q.boxes.test4(&planes[1]);
            let mask = low | high << 4;
            let (near_low, near_high) = (near_low.to_array(), near_high.to_array());
            let near: [f32; WIDTH] = std::array::from_fn(|i| if i < 4 { near_low[i] } else { near_high[i - 4] });
            let mut mask = mask;
            if ANY && mask != 0 {
                // Any hit ends the query: order matters less than the few
                // unpredictable branches a sort costs.
                while mask & (mask - 1) != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    stack.push((children[i], near[i]));
                }
                current = children[mask.trailing_zeros() as usize];
                continue;
            }
            if mask != 0 {
                // Nearest child next, the others on the stack farthest first. One or
                // two hits (the common cases) take no sorting.
                let a = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    current = children[a];
                    continue;
                }
                let b = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (near_first, far_first) = if near[a] <= near[b] { (a, b) } else { (b, a) };
                if mask == 0 {
                    stack.push((children[far_first], near[far_first]));
                    current = children[near_first];
                    continue;
                }
                let mut hits = [(0.0, 0); WIDTH];
                hits[0] = (near[far_first], children[far_first]);
                hits[1] = (near[near_first], children[near_first]);
                let mut n = 2;
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    // Insertion, farthest first: the nearest ends up last.
                    let mut j = n;
                    while j > 0 && hits[j - 1].0 < near[i] {
                        hits[j] = hits[j - 1];
                        j -= 1;
                    }
                    hits[j] = (near[i], children[i]);
                    n += 1;
                }
                for &(t, r) in &hits[..n - 1] {
                    stack.push((r, t));
                }
                current = hits[n - 1].1;
                continue;
            }
        }
        loop {
            match stack.pop() {
                None => return best,
                Some((r, t)) if ANY || t <= q.t_max => {
                    current = r;
                    break;
                }
                Some(_) => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::Binary;

    /// A tree forced into a chain, one leaf per binary level, over `n` triangles
    /// stacked along z (triangle `k` at `z = k`, shifted about in x and y): every
    /// vertical ray enters every box, so the traversal stack grows by seven entries
    /// per eight-wide level.
    fn chain(keys: usize, n: u32) -> Bvh {
        let mut positions = Vec::new();
        for key in 0..keys {
            for k in 0..n {
                let o = Vec3::new((k % 7) as f32 * 0.1, (k % 5) as f32 * 0.1, k as f32) + Vec3::X * key as f32 * 0.05;
                positions.extend([
                    o + Vec3::new(-2.0, -2.0, 0.0),
                    o + Vec3::new(2.0, -2.0, 0.0),
                    o + Vec3::new(0.0, 2.0, 0.0),
                ]);
            }
        }
        let triangles = (0..n).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
        let geometry = MotionTriangles::new(keys, 3 * n as usize, positions, triangles).expect("valid");
        let p = geometry.positions();
        let v = geometry.vertex_count();
        let segments = geometry.segment_count();
        let bounds = |k: u32, s: usize| {
            let t = geometry.triangles()[k as usize];
            let key = |key: usize| Aabb::of(&t.map(|i| p[key * v + i as usize]));
            if keys == 1 {
                LinearBounds { start: key(0), end: key(0) }
            } else {
                LinearBounds { start: key(s), end: key(s + 1) }
            }
        };
        let tree = |s: usize| {
            let mut node = Binary::Leaf { bounds: bounds(n - 1, s), start: n - 1, count: 1 };
            for k in (0..n - 1).rev() {
                let leaf = Binary::Leaf { bounds: bounds(k, s), start: k, count: 1 };
                node = Binary::Inner { bounds: leaf.bounds().union(node.bounds()), children: Box::new([leaf, node]) };
            }
            collapsed(&node, (0..n).collect())
        };
        let trees = if keys == 1 {
            Trees::Static(static_tree(&geometry, tree(0)))
        } else {
            Trees::Motion(keyed_tree(&geometry, tree(segments / 2)))
        };
        Bvh { geometry, trees }
    }

    #[test]
    fn chains_deeper_than_the_stack_are_traversed_completely() {
        for keys in [1, 3] {
            let n = 600;
            let bvh = chain(keys, n);
            assert!(bvh.depth() > 64, "depth {}", bvh.depth());
            let g = bvh.geometry().clone();
            for s in 0..2000u32 {
                let h = |d: u32| crate::tests_support::unit(s, d);
                let up = s % 2 == 0;
                let z = if up { -1.0 } else { n as f32 + 1.0 };
                let origin = Vec3::new(h(0) * 4.0 - 2.0, h(1) * 4.0 - 2.0, z);
                let direction = Vec3::new(h(2) * 0.02 - 0.01, h(3) * 0.02 - 0.01, if up { 1.0 } else { -1.0 });
                let t_min = h(4) * n as f32;
                let t_max = if s % 3 == 0 { f32::INFINITY } else { t_min + h(5) * 20.0 };
                let ray = Ray::new(origin, direction, t_min, t_max, h(6));
                let brute: Option<(f32, u32)> = (0..n)
                    .filter_map(|k| Some((ray.intersect_triangle(g.triangle_at(k, ray.time)?)?.0, k)))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                assert_eq!(bvh.occluded(&ray), brute.is_some(), "{ray:?}");
                assert_eq!(bvh.closest_hit(&ray).map(|h| (h.t, h.triangle)), brute, "{ray:?}");
            }
        }
    }

    #[test]
    fn the_stack_spills_and_stays_last_in_first_out() {
        let mut stack = Stack::new();
        for i in 0..200u32 {
            stack.push((i, i as f32));
        }
        for i in (0..200u32).rev() {
            assert_eq!(stack.pop(), Some((i, i as f32)));
        }
        assert_eq!(stack.pop(), None);
    }
}
