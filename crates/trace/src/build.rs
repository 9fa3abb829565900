//! Binned SAH build of one time segment's tree over linear bounds, collapsed to
//! eight-wide nodes.

use glam::{Vec3, Vec3A};

/// An axis-aligned box; empty is `lo = +inf, hi = -inf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aabb {
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Aabb {
    pub const EMPTY: Self = Self { lo: Vec3::INFINITY, hi: Vec3::NEG_INFINITY };

    pub fn of(points: &[Vec3]) -> Self {
        points.iter().fold(Self::EMPTY, |b, &p| b.grow(p))
    }

    #[inline]
    pub fn grow(self, p: Vec3) -> Self {
        Self { lo: self.lo.min(p), hi: self.hi.max(p) }
    }

    #[inline]
    pub fn union(self, o: Self) -> Self {
        Self { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }

    #[inline]
    pub fn center(self) -> Vec3 {
        self.lo * 0.5 + self.hi * 0.5
    }

    /// Half the surface area, in double precision (huge boxes must not overflow);
    /// 0 for an empty box.
    #[inline]
    pub fn half_area(self) -> f64 {
        let d = self.hi - self.lo;
        if d.x < 0.0 || d.y < 0.0 || d.z < 0.0 {
            return 0.0;
        }
        let (x, y, z) = (f64::from(d.x), f64::from(d.y), f64::from(d.z));
        x * y + y * z + z * x
    }
}

/// A box at the start and at the end of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinearBounds {
    pub start: Aabb,
    pub end: Aabb,
}

impl LinearBounds {
    pub const EMPTY: Self = Self { start: Aabb::EMPTY, end: Aabb::EMPTY };

    #[inline]
    pub fn union(self, o: Self) -> Self {
        Self { start: self.start.union(o.start), end: self.end.union(o.end) }
    }

    /// The SAH area of a moving box: the sum of both ends' areas (proportional to
    /// the time-averaged area of the lerped box, up to the cross term).
    #[inline]
    pub fn area(self) -> f64 {
        self.start.half_area() + self.end.half_area()
    }
}

/// Triangles in a leaf at most (a leaf reference keeps `count - 1` in 3 bits).
pub(crate) const MAX_LEAF: usize = 4;
const BINS: usize = 16;
/// Beyond this binary depth the build splits at the object median, so that the
/// tree's depth (and the build's recursion) stays bounded whatever the input.
const SAH_DEPTH: u32 = 200;
/// Subsets at least this large build their two halves in parallel.
const PARALLEL: usize = 4096;
/// Cost of a node visit against that of one triangle in a leaf. A leaf costs one
/// packet test however full it is, so this is high: it favours fuller leaves
/// (on the fur fixture 3 did best of 1 to 4, on a noisy shared machine).
const TRAVERSAL_COST: f64 = 3.0;

/// A binary node; leaves hold `ids[start..start + count]`.
#[derive(Debug)]
pub(crate) enum Binary {
    Leaf { bounds: LinearBounds, start: u32, count: u32 },
    Inner { bounds: LinearBounds, children: Box<[Binary; 2]> },
}

impl Binary {
    pub fn bounds(&self) -> LinearBounds {
        match self {
            Self::Leaf { bounds, .. } | Self::Inner { bounds, .. } => *bounds,
        }
    }
}

/// Builds over the triangles `ids` with bounds `bounds[id]` (`ids` reordered in place
/// into leaf order); `start` is the offset of `ids` in the whole id array.
pub(crate) fn build(bounds: &[LinearBounds], ids: &mut [u32], start: u32, depth: u32) -> Binary {
    // The build reads each triangle's bounds and centroid at every level it passes:
    // kept beside the id and moved with it, they are read in order, not gathered
    // from all over the arrays (which, past the caches, was most of the time).
    // Boxes that do not move (one key, or the moment trees' middle key) are held
    // once: 64-byte records instead of 96-byte ones, the same tree; the `trace`
    // bench's one-moment build took 10.3 ms instead of 13.2.
    if ids.iter().all(|&id| bounds[id as usize].start == bounds[id as usize].end) {
        build_as::<Still>(bounds, ids, start, depth)
    } else {
        build_as::<Bounds>(bounds, ids, start, depth)
    }
}

fn build_as<B: Span>(bounds: &[LinearBounds], ids: &mut [u32], start: u32, depth: u32) -> Binary {
    let mut records: Vec<Record<B>> = ids.iter().map(|&id| Record::new(bounds[id as usize], id)).collect();
    let tree = build_records(&mut records, start, depth, None);
    for (id, r) in ids.iter_mut().zip(&records) {
        *id = r.id;
    }
    tree
}

/// How the build holds a triangle's bounds: [`Bounds`] (a box at each end of the
/// segment) or [`Still`] (one box, for boxes that do not move). Both give the same
/// areas, so the same tree.
trait Span: Copy + Send + Sync + std::fmt::Debug {
    const EMPTY: Self;
    fn of(b: LinearBounds) -> Self;
    fn union(self, o: Self) -> Self;
    fn linear(self) -> LinearBounds;
}

impl Span for Bounds {
    const EMPTY: Self = Bounds::EMPTY;
    #[inline]
    fn of(b: LinearBounds) -> Self {
        Self::from(b)
    }
    #[inline]
    fn union(self, o: Self) -> Self {
        Bounds::union(self, o)
    }
    #[inline]
    fn linear(self) -> LinearBounds {
        LinearBounds::from(self)
    }
}

/// A box that does not move, in SIMD lanes: low and high.
#[derive(Debug, Clone, Copy)]
struct Still([Vec3A; 2]);

impl Span for Still {
    const EMPTY: Self = Self([Vec3A::INFINITY, Vec3A::NEG_INFINITY]);
    #[inline]
    fn of(b: LinearBounds) -> Self {
        Self([b.start.lo.into(), b.start.hi.into()])
    }
    #[inline]
    fn union(self, o: Self) -> Self {
        Self([self.0[0].min(o.0[0]), self.0[1].max(o.0[1])])
    }
    #[inline]
    fn linear(self) -> LinearBounds {
        let b = Aabb { lo: self.0[0].into(), hi: self.0[1].into() };
        LinearBounds { start: b, end: b }
    }
}

/// A triangle as the build moves it: its linear bounds, their centroid, its id,
/// in SIMD lanes ([`Vec3A`]: a box union is two instructions).
#[derive(Debug, Clone, Copy)]
struct Record<B> {
    bounds: B,
    centroid: Vec3A,
    id: u32,
}

impl<B: Span> Record<B> {
    /// The centroid is the mean of the start and end boxes' centres.
    fn new(b: LinearBounds, id: u32) -> Self {
        let centroid = b.start.center() * 0.5 + b.end.center() * 0.5;
        Self { bounds: B::of(b), centroid: centroid.into(), id }
    }
}

/// [`LinearBounds`] in SIMD lanes: start low and high, end low and high.
#[derive(Debug, Clone, Copy)]
struct Bounds([Vec3A; 4]);

impl Bounds {
    const EMPTY: Self = Self([Vec3A::INFINITY, Vec3A::NEG_INFINITY, Vec3A::INFINITY, Vec3A::NEG_INFINITY]);

    #[inline]
    fn union(self, o: Self) -> Self {
        let [a, b, c, d] = self.0;
        let [e, f, g, h] = o.0;
        Self([a.min(e), b.max(f), c.min(g), d.max(h)])
    }
}

impl From<LinearBounds> for Bounds {
    fn from(b: LinearBounds) -> Self {
        Self([b.start.lo.into(), b.start.hi.into(), b.end.lo.into(), b.end.hi.into()])
    }
}

impl From<Bounds> for LinearBounds {
    fn from(Bounds([a, b, c, d]): Bounds) -> Self {
        Self { start: Aabb { lo: a.into(), hi: b.into() }, end: Aabb { lo: c.into(), hi: d.into() } }
    }
}

/// The tree over `records`; `known`: their bounds and centroid bounds when the
/// parent's bins already hold them (a pass over the records less per level).
fn build_records<B: Span>(records: &mut [Record<B>], start: u32, depth: u32, known: Option<Extent<B>>) -> Binary {
    let n = records.len();
    let Extent { bounds: lanes, lo, hi } = known.unwrap_or_else(|| Extent::of(records));
    let bounds = lanes.linear();
    let centroids = Aabb { lo: lo.into(), hi: hi.into() };
    let leaf = || Binary::Leaf { bounds, start, count: n as u32 };
    if n <= 1 {
        return leaf();
    }
    if n <= SWEEP_UP_TO && depth < SAH_DEPTH {
        let (cost, mid) = sweep_split(records);
        if leaf_is_cheaper(n, cost, bounds) {
            return leaf();
        }
        return split_at(records, mid, bounds, start, depth);
    }
    let split = if depth < SAH_DEPTH { sah_split(records, centroids) } else { None };
    let mid = match split {
        Some((cost, axis, bin, sides)) => {
            if leaf_is_cheaper(n, cost, bounds) {
                return leaf();
            }
            let (lo, scale) = bin_mapping(centroids, axis);
            let mid = partition(records, |r| bin_of(r.centroid[axis], lo, scale) <= bin);
            // The partition puts exactly the records of bins up to `bin` left: the
            // bins' sums are the halves' extents.
            return split_with(records, mid, bounds, start, depth, sides.map(Some));
        }
        None if n <= MAX_LEAF => return leaf(),
        None => {
            // No useful binning (equal centroids, or too deep): object median on
            // the widest centroid axis.
            let axis = (centroids.hi - centroids.lo).max_position();
            let mid = n / 2;
            records.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
            mid
        }
    };
    split_at(records, mid, bounds, start, depth)
}

/// Whether `n` triangles in `bounds` make a cheaper leaf than their best split of
/// SAH `cost` (areas times counts) does, and fit in one.
fn leaf_is_cheaper(n: usize, cost: f64, bounds: LinearBounds) -> bool {
    n <= MAX_LEAF && n as f64 <= TRAVERSAL_COST + cost / bounds.area().max(f64::MIN_POSITIVE)
}

/// The inner node of `records` split at `mid`, its halves built (in parallel when
/// large).
fn split_at<B: Span>(records: &mut [Record<B>], mid: usize, bounds: LinearBounds, start: u32, depth: u32) -> Binary {
    split_with(records, mid, bounds, start, depth, [None, None])
}

/// [`split_at`] with the halves' extents where they are known.
fn split_with<B: Span>(
    records: &mut [Record<B>],
    mid: usize,
    bounds: LinearBounds,
    start: u32,
    depth: u32,
    [a, b]: [Option<Extent<B>>; 2],
) -> Binary {
    let n = records.len();
    let (left, right) = records.split_at_mut(mid);
    let right_start = start + mid as u32;
    let children = if n >= PARALLEL {
        rayon::join(|| build_records(left, start, depth + 1, a), || build_records(right, right_start, depth + 1, b))
    } else {
        (build_records(left, start, depth + 1, a), build_records(right, right_start, depth + 1, b))
    };
    Binary::Inner { bounds, children: Box::new([children.0, children.1]) }
}

/// The bounds of some records and of their centroids.
#[derive(Debug, Clone, Copy)]
struct Extent<B> {
    bounds: B,
    lo: Vec3A,
    hi: Vec3A,
}

impl<B: Span> Extent<B> {
    const EMPTY: Self = Self { bounds: B::EMPTY, lo: Vec3A::INFINITY, hi: Vec3A::NEG_INFINITY };

    fn of(records: &[Record<B>]) -> Self {
        records.iter().fold(Self::EMPTY, |e, r| e.add(r))
    }

    #[inline]
    fn add(self, r: &Record<B>) -> Self {
        Self { bounds: self.bounds.union(r.bounds), lo: self.lo.min(r.centroid), hi: self.hi.max(r.centroid) }
    }

    #[inline]
    fn union(self, o: Self) -> Self {
        Self { bounds: self.bounds.union(o.bounds), lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }
}

fn bin_mapping(centroids: Aabb, axis: usize) -> (f32, f32) {
    let lo = centroids.lo[axis];
    let extent = centroids.hi[axis] - lo;
    (lo, BINS as f32 * (1.0 - 1e-6) / extent)
}

#[inline]
fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// Bin counts and boxes along the three axes.
struct Bins<B> {
    counts: [[usize; BINS]; 3],
    /// Per bin, its records' bounds and centroid bounds.
    boxes: [[Extent<B>; BINS]; 3],
}

impl<B: Span> Bins<B> {
    fn new() -> Self {
        Self { counts: [[0; BINS]; 3], boxes: [[Extent::EMPTY; BINS]; 3] }
    }

    fn add(&mut self, records: &[Record<B>], mapping: &[Option<(f32, f32)>; 3]) {
        for r in records {
            for (axis, map) in mapping.iter().enumerate() {
                if let Some((lo, scale)) = *map {
                    let i = bin_of(r.centroid[axis], lo, scale);
                    self.counts[axis][i] += 1;
                    self.boxes[axis][i] = self.boxes[axis][i].add(r);
                }
            }
        }
    }

    fn merge(mut self, o: &Self) -> Self {
        for axis in 0..3 {
            for i in 0..BINS {
                self.counts[axis][i] += o.counts[axis][i];
                self.boxes[axis][i] = self.boxes[axis][i].union(o.boxes[axis][i]);
            }
        }
        self
    }
}

/// Subsets larger than this are binned along one axis.
const ONE_AXIS_ABOVE: usize = 1 << 10;

/// Subsets at least twice this large are binned in parallel, in chunks of this size.
const PARALLEL_BINNING: usize = 1 << 16;

/// The cheapest binned split over all three axes, binned in one pass: (SAH cost,
/// axis, last bin of the left side, the extents of both sides), or `None` when the
/// centroids do not spread.
fn sah_split<B: Span>(records: &[Record<B>], centroids: Aabb) -> Option<(f64, usize, usize, [Extent<B>; 2])> {
    // Large subsets are binned along their widest centroid axis only: a third of
    // the work where the build spends most, for splits about as good.
    let widest = (centroids.hi - centroids.lo).max_position();
    let mapping: [Option<(f32, f32)>; 3] = std::array::from_fn(|axis| {
        let extent = centroids.hi[axis] - centroids.lo[axis];
        let (lo, scale) = bin_mapping(centroids, axis);
        let binned = records.len() <= ONE_AXIS_ABOVE || axis == widest;
        (binned && extent > 0.0 && extent.is_finite() && scale.is_finite()).then_some((lo, scale))
    });
    if mapping.iter().all(Option::is_none) {
        return None;
    }
    // Bins are sums, so chunks binned apart and merged give the same bins.
    let bins = if records.len() >= 2 * PARALLEL_BINNING {
        use rayon::prelude::*;
        records
            .par_chunks(PARALLEL_BINNING)
            .map(|chunk| {
                let mut b = Bins::new();
                b.add(chunk, &mapping);
                b
            })
            .reduce(Bins::new, |a, b| a.merge(&b))
    } else {
        let mut b = Bins::new();
        b.add(records, &mapping);
        b
    };
    let mut best: Option<(f64, usize, usize)> = None;
    for axis in (0..3).filter(|&a| mapping[a].is_some()) {
        let counts = &bins.counts[axis];
        let boxes = bins.boxes[axis].map(|e| e.bounds.linear());
        // Right-to-left sweep: the cost of everything right of each plane.
        let mut right_cost = [0.0f64; BINS];
        let (mut acc, mut count) = (LinearBounds::EMPTY, 0usize);
        for i in (1..BINS).rev() {
            acc = acc.union(boxes[i]);
            count += counts[i];
            right_cost[i] = acc.area() * count as f64;
        }
        let (mut acc, mut count) = (LinearBounds::EMPTY, 0usize);
        for i in 0..BINS - 1 {
            acc = acc.union(boxes[i]);
            count += counts[i];
            if count == 0 || count == records.len() {
                continue;
            }
            let cost = acc.area() * count as f64 + right_cost[i + 1];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, i));
            }
        }
    }
    best.map(|(cost, axis, bin)| {
        let side = |bins: &[Extent<B>]| bins.iter().fold(Extent::EMPTY, |a, &b| a.union(b));
        let boxes = &bins.boxes[axis];
        (cost, axis, bin, [side(&boxes[..=bin]), side(&boxes[bin + 1..])])
    })
}

/// Subsets at most this large are split by sorting them along each axis and
/// sweeping every split between neighbours (exact SAH over object splits), not
/// binned: for a handful of triangles the bins' fixed cost (48 boxes to clear, merge
/// and sweep per node) was most of the build.
const SWEEP_UP_TO: usize = 16;

/// The cheapest split of 2 to [`SWEEP_UP_TO`] records between neighbours along an
/// axis: (SAH cost, size of the left side), with `records` left sorted along that
/// axis (centroids, ties by id, so the order does not depend on the input's).
fn sweep_split<B: Span>(records: &mut [Record<B>]) -> (f64, usize) {
    let n = records.len();
    debug_assert!((2..=SWEEP_UP_TO).contains(&n));
    let order = |axis: usize| {
        move |a: &Record<B>, b: &Record<B>| a.centroid[axis].total_cmp(&b.centroid[axis]).then(a.id.cmp(&b.id))
    };
    let mut best = (f64::INFINITY, 0, n / 2);
    let mut right_cost = [0.0f64; SWEEP_UP_TO];
    for axis in 0..3 {
        records.sort_unstable_by(order(axis));
        let mut acc = B::EMPTY;
        for i in (1..n).rev() {
            acc = acc.union(records[i].bounds);
            right_cost[i] = acc.linear().area() * (n - i) as f64;
        }
        let mut acc = B::EMPTY;
        for i in 1..n {
            acc = acc.union(records[i - 1].bounds);
            let cost = acc.linear().area() * i as f64 + right_cost[i];
            if cost < best.0 {
                best = (cost, axis, i);
            }
        }
    }
    if best.1 != 2 {
        records.sort_unstable_by(order(best.1));
    }
    (best.0, best.2)
}

/// Moves the records for which `left` holds to the front; returns how many there are.
fn partition<B: Span>(records: &mut [Record<B>], left: impl Fn(&Record<B>) -> bool) -> usize {
    // From both ends (Hoare): each record is moved at most once.
    let (mut i, mut j) = (0, records.len());
    loop {
        while i < j && left(&records[i]) {
            i += 1;
        }
        while i < j && !left(&records[j - 1]) {
            j -= 1;
        }
        if i + 1 >= j {
            return i;
        }
        records.swap(i, j - 1);
        i += 1;
        j -= 1;
    }
}

/// An eight-wide node before its boxes are laid out: children are references as in
/// [`crate::bvh`] (a node index, or a leaf).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Wide {
    pub bounds: [Option<LinearBounds>; WIDTH],
    pub children: [u32; WIDTH],
}

/// Children of a wide node.
pub(crate) const WIDTH: usize = 8;

/// Set in a reference to a leaf; the rest is `start << 3 | (count - 1)`.
pub(crate) const LEAF: u32 = 1 << 31;
/// An empty child slot (or an empty tree's root).
pub(crate) const NONE: u32 = u32::MAX;

pub(crate) fn leaf_ref(start: u32, count: u32) -> u32 {
    LEAF | (start << 3) | (count - 1)
}

/// Collapses a binary tree into eight-wide nodes in depth-first order (node 0 is the
/// root unless the root is a leaf), choosing which binary nodes become wide nodes
/// so that the wide nodes' summed surface area, what rays pay for visiting them, is
/// least: the dynamic programme of Ylitie, Karras and Laine ("Efficient Incoherent
/// Ray Traversal on GPUs Through Compressed Wide BVHs", HPG 2017), over the binary
/// tree's own leaves (their areas are paid however they are grouped). Returns the
/// root reference and the depth in eight-wide levels (a lone leaf is depth 1).
///
/// Greedily opening each wide node's inner child of largest area until it had eight
/// made wide nodes of 4.2 children on average on `fur_ball_20k`; this collapse
/// keeps the image and cuts the ray queries' instructions (see `docs/design.md`).
pub(crate) fn collapse(root: &Binary, out: &mut Vec<Wide>) -> (u32, u32) {
    let mut tables = Vec::new();
    table(root, &mut tables);
    emit(root, &tables, 0, out)
}

/// One binary node's choices, the nodes in pre-order: `cost[i]` is the least summed
/// area of the wide nodes its subtree makes when it fills at most `i` (1 to
/// [`WIDTH`]) child slots of a wide node above it, and `split[i]` how: 0 as one
/// child (a leaf, or a wide node of its own), `k` as its left subtree in `k` slots
/// and its right in `i - k`. `split[0]` is the left subtree's share of the eight
/// slots of the node's own wide node.
#[derive(Debug, Clone, Copy)]
struct Table {
    cost: [f64; WIDTH + 1],
    split: [u8; WIDTH + 1],
    /// Binary nodes in the subtree: its tables are this one and the next `len - 1`.
    len: usize,
}

/// Pushes the tables of `node`'s subtree, in pre-order; returns `node`'s index.
fn table(node: &Binary, tables: &mut Vec<Table>) -> usize {
    let index = tables.len();
    // A leaf fills one slot and makes no wide node: cost 0 however many slots.
    tables.push(Table { cost: [0.0; WIDTH + 1], split: [0; WIDTH + 1], len: 1 });
    if let Binary::Inner { children, .. } = node {
        let left = table(&children[0], tables);
        let right = table(&children[1], tables);
        let (l, r) = (tables[left], tables[right]);
        // The two subtrees in at most `i` slots, and the left one's share (at least
        // one slot each, whatever the costs compare as).
        let spread = |i: usize| {
            (1..i)
                .map(|k| (l.cost[k] + r.cost[i - k], k as u8))
                .fold((f64::INFINITY, 1), |a, b| if b.0 < a.0 { b } else { a })
        };
        // As one child: a wide node here, its children the subtrees' in eight slots.
        let (children_cost, share) = spread(WIDTH);
        let whole = node.bounds().area() + children_cost;
        let t = &mut tables[index];
        t.len = 1 + l.len + r.len;
        (t.cost[1], t.split[0]) = (whole, share);
        for i in 2..=WIDTH {
            let (cost, k) = spread(i);
            (t.cost[i], t.split[i]) = if cost < whole { (cost, k) } else { (whole, 0) };
        }
    }
    index
}

/// Writes the wide node of `node` (whose table is `tables[index]`) and those below
/// it, in depth-first order.
fn emit(node: &Binary, tables: &[Table], index: usize, out: &mut Vec<Wide>) -> (u32, u32) {
    let children = match node {
        Binary::Leaf { start, count, .. } => return (leaf_ref(*start, *count), 1),
        Binary::Inner { children, .. } => children,
    };
    // The subtrees in eight slots, as `table` chose for this node's own wide node.
    let (left, right) = subtrees(tables, index);
    let share = usize::from(tables[index].split[0]);
    let mut kids = Vec::with_capacity(WIDTH);
    gather(&children[0], tables, left, share, &mut kids);
    gather(&children[1], tables, right, WIDTH - share, &mut kids);
    let at = out.len();
    out.push(Wide { bounds: [None; WIDTH], children: [NONE; WIDTH] });
    let mut depth = 0;
    for (slot, &(kid, kid_index)) in kids.iter().enumerate() {
        let (r, d) = emit(kid, tables, kid_index, out);
        depth = depth.max(d);
        out[at].bounds[slot] = Some(kid.bounds());
        out[at].children[slot] = r;
    }
    (at as u32, depth + 1)
}

/// `node`'s subtree (its table at `index`) in at most `slots` children of a wide
/// node, with their tables' indices: `node` itself, or its subtrees' children as
/// its table chose.
fn gather<'b>(node: &'b Binary, tables: &[Table], index: usize, slots: usize, kids: &mut Vec<(&'b Binary, usize)>) {
    let k = tables[index].split[slots] as usize;
    match node {
        Binary::Inner { children, .. } if k > 0 => {
            let (left, right) = subtrees(tables, index);
            gather(&children[0], tables, left, k, kids);
            gather(&children[1], tables, right, slots - k, kids);
        }
        _ => kids.push((node, index)),
    }
}

/// The table indices of the two subtrees of the inner node whose table is
/// `tables[index]` (pre-order: the left one next, the right one after it).
fn subtrees(tables: &[Table], index: usize) -> (usize, usize) {
    (index + 1, index + 1 + tables[index + 1].len)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bounds of moving boxes scattered over a few clusters (so that subsets bin
    /// along every axis, and some split by the sweep), from a fixed hash.
    fn scattered(n: u32) -> Vec<LinearBounds> {
        let unit = |i: u32, d: u32| {
            let mut x = i.wrapping_mul(0x9e37_79b9) ^ d.wrapping_mul(0x85eb_ca6b);
            x ^= x >> 15;
            x = x.wrapping_mul(0x2c1b_3c6d);
            x ^= x >> 12;
            (x >> 8) as f32 / (1u32 << 24) as f32
        };
        (0..n)
            .map(|i| {
                let cluster = Vec3::splat((i % 7) as f32 * 10.0);
                let p = cluster + Vec3::new(unit(i, 0), unit(i, 1), unit(i, 2)) * 4.0;
                let size = Vec3::new(unit(i, 3), unit(i, 4), unit(i, 5)) * 0.5;
                let step = Vec3::new(unit(i, 6), unit(i, 7), unit(i, 8)) - 0.5;
                let start = Aabb { lo: p, hi: p + size };
                let end = Aabb { lo: start.lo + step, hi: start.hi + step };
                LinearBounds { start, end }
            })
            .collect()
    }

    /// Every node's bounds are exactly the union of its triangles' bounds, whether
    /// they were computed from the records or summed from the parent's bins.
    #[test]
    fn every_node_bounds_exactly_its_triangles() {
        for n in [3, 17, 1000, 3000, 20_000] {
            let bounds = scattered(n);
            let mut ids: Vec<u32> = (0..n).collect();
            let tree = build(&bounds, &mut ids, 0, 0);
            // Returns the range of `ids` under `node`, after checking it.
            fn check(node: &Binary, ids: &[u32], bounds: &[LinearBounds]) -> (u32, u32) {
                let (range, got) = match node {
                    Binary::Leaf { bounds: b, start, count } => ((*start, start + count), *b),
                    Binary::Inner { bounds: b, children } => {
                        let (a, _) = check(&children[0], ids, bounds);
                        let (_, z) = check(&children[1], ids, bounds);
                        ((a, z), *b)
                    }
                };
                let want = ids[range.0 as usize..range.1 as usize]
                    .iter()
                    .fold(LinearBounds::EMPTY, |acc, &id| acc.union(bounds[id as usize]));
                assert_eq!(got, want, "node over ids {range:?}");
                range
            }
            assert_eq!(check(&tree, &ids, &bounds), (0, n));
            let mut sorted = ids.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n).collect::<Vec<_>>(), "every triangle in one leaf");
        }
    }

    /// The collapse this one replaced: each wide node opens its inner child of
    /// largest area until it has eight.
    fn greedy(node: &Binary, out: &mut Vec<Wide>) -> u32 {
        let children = match node {
            Binary::Leaf { start, count, .. } => return leaf_ref(*start, *count),
            Binary::Inner { children, .. } => children,
        };
        let mut kids: Vec<&Binary> = vec![&children[0], &children[1]];
        while kids.len() < WIDTH {
            let inner = kids.iter().enumerate().filter(|(_, k)| matches!(k, Binary::Inner { .. }));
            let Some((i, _)) = inner.max_by(|a, b| a.1.bounds().area().total_cmp(&b.1.bounds().area())) else {
                break;
            };
            if let Binary::Inner { children, .. } = kids[i] {
                kids[i] = &children[0];
                kids.insert(i + 1, &children[1]);
            }
        }
        let at = out.len();
        out.push(Wide { bounds: [None; WIDTH], children: [NONE; WIDTH] });
        for (slot, kid) in kids.iter().enumerate() {
            let r = greedy(kid, out);
            out[at].bounds[slot] = Some(kid.bounds());
            out[at].children[slot] = r;
        }
        at as u32
    }

    /// The wide nodes' summed area, after checking the tree's shape (root reference
    /// `root`): two to eight children a node in its first slots, children after
    /// their parent, every leaf of `binary` once.
    fn wide_area(binary: &Binary, root: u32, wide: &[Wide]) -> f64 {
        let mut leaves = Vec::new();
        if root & LEAF != 0 {
            assert!(wide.is_empty(), "a lone leaf needs no node");
            leaves.push(root);
        } else {
            assert_eq!(root, 0, "the root node comes first");
        }
        for (n, w) in wide.iter().enumerate() {
            let used = w.children.iter().take_while(|&&c| c != NONE).count();
            assert!((2..=WIDTH).contains(&used), "node {n}: {used} children");
            assert!(w.children[used..].iter().all(|&c| c == NONE), "node {n}: a gap between children");
            for &c in &w.children[..used] {
                if c & LEAF != 0 {
                    leaves.push(c);
                } else {
                    assert!(c as usize > n && (c as usize) < wide.len(), "node {n}: child {c}");
                }
            }
        }
        fn binary_leaves(node: &Binary, out: &mut Vec<u32>) {
            match node {
                Binary::Leaf { start, count, .. } => out.push(leaf_ref(*start, *count)),
                Binary::Inner { children, .. } => children.iter().for_each(|c| binary_leaves(c, out)),
            }
        }
        let mut want = Vec::new();
        binary_leaves(binary, &mut want);
        leaves.sort_unstable();
        want.sort_unstable();
        assert_eq!(leaves, want, "every leaf once");
        let boxes = |w: &Wide| w.bounds.iter().flatten().fold(LinearBounds::EMPTY, |a, &b| a.union(b)).area();
        wide.iter().map(boxes).sum()
    }

    /// The collapse keeps every leaf once in well-formed nodes, and its nodes' summed
    /// area (what rays pay for visiting them) is never more than the greedy
    /// collapse's, and less on scattered boxes.
    #[test]
    fn collapse_is_well_formed_and_costs_no_more_than_greedy() {
        let mut gained = 0;
        for n in [2, 5, 9, 64, 1000, 3000, 20_000] {
            let bounds = scattered(n);
            let mut ids: Vec<u32> = (0..n).collect();
            let tree = build(&bounds, &mut ids, 0, 0);
            let (mut optimal, mut reference) = (Vec::new(), Vec::new());
            let (root, depth) = collapse(&tree, &mut optimal);
            assert!(depth >= 1);
            let greedy_root = greedy(&tree, &mut reference);
            let (a, b) = (wide_area(&tree, root, &optimal), wide_area(&tree, greedy_root, &reference));
            assert!(a <= b * (1.0 + 1e-12), "{n} boxes: {a} against greedy {b}");
            gained += usize::from(a < b * (1.0 - 1e-9));
        }
        assert!(gained >= 2, "fewer, fuller nodes on the larger trees");
    }
}
