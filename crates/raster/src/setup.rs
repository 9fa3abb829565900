//! Triangle setup and coverage in fixed point with a top-left fill rule.

use glam::{Vec3, Vec3A};

/// Bits of sub-pixel precision of vertex and sample positions.
pub const SUBPIXEL_BITS: u32 = 8;
/// `1 << SUBPIXEL_BITS`.
pub const SUBPIXEL_SCALE: f32 = (1 << SUBPIXEL_BITS) as f32;
/// Raster coordinates beyond this many pixels from the origin are not representable
/// (the products of edge functions must fit in `i64`); such instances are culled.
pub const GUARD_BAND: f32 = (1 << 22) as f32;

/// Samples [`MovingTriangle::test_lanes`] tests together.
pub const LANES: usize = 8;

/// A raster coordinate in fixed point (rounded to the nearest step, halves away
/// from zero: the same as `(x * SUBPIXEL_SCALE).round() as i64`, without the
/// library call `round` is on targets without SSE4.1).
#[inline]
#[must_use]
pub fn to_fixed(x: f32) -> i64 {
    snap(x * SUBPIXEL_SCALE)
}

/// `v.round() as i64` (halves away from zero), branch-free: `v` plus a half of its
/// sign is exact in double precision, and the conversion truncates toward zero.
/// (Truncating in single precision and comparing the remainder with a half gave
/// the same integers at 1.2x the setup time: `raster_moving/instances`.)
#[inline]
fn snap(v: f32) -> i64 {
    let v = f64::from(v);
    (v + 0.5f64.copysign(v)) as i64
}

/// A sample that a triangle covers: perspective-correct barycentrics of the
/// triangle's vertices (as given to [`TriangleSetup::new`]) and depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub barycentrics: Vec3,
    pub depth: f32,
}

/// One triangle instance, set up for sample tests.
///
/// Edge function of the edge `a -> b` at `p`:
/// `E(p) = (b.x - a.x)(p.y - a.y) - (b.y - a.y)(p.x - a.x)`, evaluated exactly in
/// `i64` on positions snapped to 1/256 pixel. With the vertices ordered so that the
/// area is positive, the interior has every `E > 0`. A sample exactly on an edge
/// belongs to the triangle only if the edge is a *top* edge (horizontal, interior
/// below, in +Y-down raster space) or a *left* edge (interior to its right): the two
/// triangles sharing an edge traverse it in opposite directions, so exactly one of
/// them takes such a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleSetup {
    v: [[i64; 2]; 3],
    /// Edge functions as `E(p) = a * x + b * y + c` (bias folded into `c`), for the
    /// edges opposite vertices 0, 1, 2.
    edges: [[i64; 3]; 3],
    /// Per edge, 0 for top-left edges and -1 otherwise: `E + bias >= 0` is inside.
    bias: [i64; 3],
    inv_area: f32,
    /// 1 / depth per vertex, in the original vertex order.
    inv_depth: Vec3,
    /// Fixed-point bounding box, inclusive.
    pub min: [i64; 2],
    pub max: [i64; 2],
    /// Whether two vertices were swapped to make the area positive.
    flipped: bool,
    /// Depth and barycentrics interpolated affinely in raster space (orthographic
    /// projection) instead of perspective-correctly.
    affine: bool,
    /// The opacity at each corner (in the original vertex order, for the whole
    /// triangle when this is a clipped piece); `None`: opaque. A sample keeps a hit
    /// only where the interpolated opacity exceeds the sample's cutoff
    /// ([`crate::SampleSet`]): stochastic transparency.
    pub opacity: Option<[f32; 3]>,
}

/// Whether a hit at (whole-triangle) barycentrics `b` is kept by a sample whose
/// opacity cutoff is `cutoff`: always for opaque triangles, else where the opacity
/// interpolated at `b` exceeds it.
#[inline]
#[must_use]
pub fn opaque_at(opacity: Option<&[f32; 3]>, b: Vec3, cutoff: f32) -> bool {
    match opacity {
        None => true,
        Some(o) => o[0] * b.x + o[1] * b.y + o[2] * b.z > cutoff,
    }
}

impl TriangleSetup {
    /// The same triangle with corner opacities (see [`TriangleSetup::opacity`]).
    #[must_use]
    pub fn with_opacity(mut self, opacity: Option<[f32; 3]>) -> Self {
        self.opacity = opacity;
        self
    }

    /// Sets up a triangle from raster positions (`x`, `y` in pixels) and depths
    /// (`z`, positive). `None` for degenerate (zero-area), non-finite or
    /// out-of-guard-band triangles. Both windings are accepted (no backface culling).
    #[must_use]
    pub fn new(vertices: [Vec3; 3]) -> Option<Self> {
        for p in &vertices {
            if !(p.x.abs() < GUARD_BAND && p.y.abs() < GUARD_BAND && p.z > 0.0 && p.z.is_finite()) {
                return None;
            }
        }
        let mut v = vertices.map(|p| [to_fixed(p.x), to_fixed(p.y)]);
        let mut area = edge(v[0], v[1], v[2]);
        let flipped = area < 0;
        if flipped {
            v.swap(1, 2);
            area = -area;
        }
        if area == 0 {
            return None;
        }
        let bias = [(1, 2), (2, 0), (0, 1)].map(|(a, b)| if is_top_left(v[a], v[b]) { 0 } else { -1 });
        let edges = [(1, 2), (2, 0), (0, 1)].map(|(a, b)| {
            let (a, b) = (v[a], v[b]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            [-dy, dx, dy * a[0] - dx * a[1]]
        });
        let min = [v[0][0].min(v[1][0]).min(v[2][0]), v[0][1].min(v[1][1]).min(v[2][1])];
        let max = [v[0][0].max(v[1][0]).max(v[2][0]), v[0][1].max(v[1][1]).max(v[2][1])];
        Some(Self {
            v,
            edges,
            bias,
            inv_area: 1.0 / area as f32,
            inv_depth: Vec3::new(1.0 / vertices[0].z, 1.0 / vertices[1].z, 1.0 / vertices[2].z),
            min,
            max,
            flipped,
            affine: false,
            opacity: None,
        })
    }

    /// The same triangle seen through an orthographic projection: raster-space
    /// barycentrics are the true ones and depth is affine in raster space.
    #[must_use]
    pub fn orthographic(mut self) -> Self {
        self.affine = true;
        self
    }

    /// A conservative fixed-point x range of the triangle within the horizontal slab
    /// `y0 <= y <= y1` (fixed point), or `None` when it misses the slab: the extent of
    /// the vertices inside the slab and of the edges' crossings of its borders, grown
    /// by one unit against rounding.
    #[must_use]
    pub fn row_span(&self, y0: i64, y1: i64) -> Option<(i64, i64)> {
        polygon_span(&self.v, self.min, self.max, y0, y1)
    }

    /// Coverage of the fixed-point sample position `(x, y)`.
    #[inline]
    #[must_use]
    pub fn test(&self, x: i64, y: i64) -> Option<Hit> {
        if x < self.min[0] || x > self.max[0] || y < self.min[1] || y > self.max[1] {
            return None;
        }
        let [e0, e1, e2] = &self.edges;
        let w0 = e0[0] * x + e0[1] * y + e0[2];
        let w1 = e1[0] * x + e1[1] * y + e1[2];
        let w2 = e2[0] * x + e2[1] * y + e2[2];
        if (w0 + self.bias[0]) | (w1 + self.bias[1]) | (w2 + self.bias[2]) < 0 {
            return None;
        }
        // Screen-space barycentrics in the original vertex order.
        let s = Vec3::new(w0 as f32, w1 as f32, w2 as f32) * self.inv_area;
        let s = if self.flipped { Vec3::new(s.x, s.z, s.y) } else { s };
        if self.affine {
            let z = self.inv_depth.recip();
            return Some(Hit { barycentrics: s, depth: s.dot(z) });
        }
        // Perspective correction: interpolate 1/depth, weight by it.
        let q = s * self.inv_depth;
        let sum = q.x + q.y + q.z;
        Some(Hit { barycentrics: q / sum, depth: 1.0 / sum })
    }
}

/// The convex hull of moving triangles' end corners, counter-clockwise (fixed
/// point), for their row spans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hull {
    v: [[i64; 2]; Hull::MAX_POINTS + 1],
    n: usize,
    min: [i64; 2],
    max: [i64; 2],
}

impl Hull {
    /// The convex hull of up to [`Hull::MAX_POINTS`] `points` (more are ignored)
    /// inside the box `min..=max`, by Andrew's monotone chain.
    #[must_use]
    pub fn of(points: &[[i64; 2]], min: [i64; 2], max: [i64; 2]) -> Self {
        let mut p = [[0i64; 2]; Self::MAX_POINTS];
        let count = points.len().min(Self::MAX_POINTS);
        p[..count].copy_from_slice(&points[..count]);
        let p = &mut p[..count];
        p.sort_unstable();
        let cross = |o: [i64; 2], a: [i64; 2], b: [i64; 2]| {
            i128::from(a[0] - o[0]) * i128::from(b[1] - o[1]) - i128::from(a[1] - o[1]) * i128::from(b[0] - o[0])
        };
        let mut h = [[0i64; 2]; Self::MAX_POINTS + 1];
        let mut n = 0;
        for &q in p.iter() {
            while n >= 2 && cross(h[n - 2], h[n - 1], q) <= 0 {
                n -= 1;
            }
            h[n] = q;
            n += 1;
        }
        let lower = n + 1;
        for &q in p.iter().rev().skip(1) {
            while n >= lower && cross(h[n - 2], h[n - 1], q) <= 0 {
                n -= 1;
            }
            h[n] = q;
            n += 1;
        }
        // The last point repeats the first.
        let n = (n - 1).max(1);
        Hull { v: h, n, min, max }
    }

    /// The most points [`Hull::of`] takes: both ends of two triangles.
    pub const MAX_POINTS: usize = 12;

    /// A conservative fixed-point x range of the hull within the slab
    /// `y0 <= y <= y1`: the extent of its vertices in the slab and of its edges'
    /// crossings of the slab's borders, grown by one unit.
    #[must_use]
    pub fn row_span(&self, y0: i64, y1: i64) -> Option<(i64, i64)> {
        polygon_span(&self.v[..self.n], self.min, self.max, y0, y1)
    }
}

/// A triangle corner moving linearly in raster space: its position (`x`, `y` in
/// pixels, positive depth `z`) at shutter fraction `time`, and its change per unit
/// of shutter. Every triangle sharing the corner must be given the same value, so
/// that they compute the same position at any moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearVertex {
    pub position: Vec3,
    pub velocity: Vec3,
    pub time: f32,
}

impl LinearVertex {
    /// A corner that does not move.
    #[must_use]
    pub fn still(position: Vec3) -> Self {
        Self { position, velocity: Vec3::ZERO, time: 0.0 }
    }

    /// The position at shutter fraction `t` (the formula [`MovingTriangle::test`]
    /// snaps).
    #[inline]
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3 {
        self.position + self.velocity * (t - self.time)
    }
}

/// A triangle over a time interval `[t0, t1)` of the shutter in which its three
/// corners move linearly ([`LinearVertex`]): the triangle a time-continuous sample
/// sees at its own time (Akenine-Möller, Munkberg and Hasselgren 2007, "Stochastic
/// rasterization using time-continuous triangles").
///
/// [`MovingTriangle::test`] evaluates the corners at the sample's time, snaps them to
/// the same fixed-point grid as [`TriangleSetup`] and applies the same top-left rule
/// to the edge functions at that moment. Triangles sharing an edge share its
/// corners' motion, so at any moment they compute the same snapped edge and a sample
/// on it is taken exactly once: watertight at every sample's own time. A corner that
/// does not move snaps exactly as [`to_fixed`] snaps it for a [`TriangleSetup`].
///
/// Bounds: the triangle at time `t` lies inside the convex hull of its corners at
/// `t0` and `t1` (a point with barycentrics `w` is an affine blend of the two ends'
/// points with the same `w`), so [`SweptBox::min`]/[`SweptBox::max`]
/// bound it over the interval and [`MovingTriangle::row_span`] row by row; its box at
/// `t` lies inside the lerp of the two ends' boxes, which gives each pixel the time
/// interval in which the triangle can reach it ([`MovingTriangle::pixel_times`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingTriangle {
    /// Corner positions in fixed-point units (x and y scaled by `SUBPIXEL_SCALE`)
    /// at `time`, their velocities, depths.
    x: [f32; 3],
    y: [f32; 3],
    dx: [f32; 3],
    dy: [f32; 3],
    z: [f32; 3],
    dz: [f32; 3],
    time: [f32; 3],
    /// The interval, its nearest depth and the box the triangle sweeps over it.
    pub swept: SweptBox,
    /// Affine depth and barycentrics (orthographic projection).
    affine: bool,
    /// Per edge, its (oriented) edge function as a polynomial in time, when the
    /// triangle's orientation is the same all interval long.
    edges: Option<[EdgePoly; 3]>,
    /// Both ends' fixed-point corners, for row spans.
    ends: [[i64; 2]; 6],
    /// As [`TriangleSetup::opacity`].
    pub opacity: Option<[f32; 3]>,
}

/// The interval of a moving triangle (or of triangles moving together over one
/// interval, as the two of a ribbon piece), the nearest depth it reaches and the
/// box it sweeps: the box of its corners at each end, linear in between (which
/// contains the corners' box at every moment, and for a group each member's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweptBox {
    /// The interval, in shutter fractions.
    pub t0: f32,
    pub t1: f32,
    /// Below the nearest depth reached over the interval (corners' depths are
    /// linear between the ends, and a hit's depth lies between them), by a margin
    /// against rounding: a sample already this close cannot be won.
    pub near: f32,
    /// The box (min x, min y, max x, max y, fixed-point units) at `t0` and at
    /// `t1`, and its change per unit of shutter.
    box0: [f32; 4],
    box1: [f32; 4],
    dbox: [f32; 4],
    /// `1 / dbox` (0 where `dbox` is 0).
    inv_dbox: [f32; 4],
    /// Slack of the box: two units, plus float rounding for far coordinates.
    slack: f32,
    /// Fixed-point bounding box of both ends, inclusive.
    pub min: [i64; 2],
    pub max: [i64; 2],
}

impl SweptBox {
    fn new(
        (t0, t1): (f32, f32),
        near: f32,
        (box0, box1): ([f32; 4], [f32; 4]),
        slack: f32,
        (min, max): ([i64; 2], [i64; 2]),
    ) -> Self {
        let per_time = if t1 > t0 { 1.0 / (t1 - t0) } else { 0.0 };
        let (mut dbox, mut inv_dbox) = ([0.0; 4], [0.0; 4]);
        for i in 0..4 {
            dbox[i] = (box1[i] - box0[i]) * per_time;
            inv_dbox[i] = if dbox[i] != 0.0 { 1.0 / dbox[i] } else { 0.0 };
        }
        Self { t0, t1, near, box0, box1, dbox, inv_dbox, slack, min, max }
    }

    /// The box swept by both over their common interval; `None` when the intervals
    /// differ.
    #[must_use]
    pub fn union(&self, other: &Self) -> Option<Self> {
        if (self.t0, self.t1) != (other.t0, other.t1) {
            return None;
        }
        let join = |a: [f32; 4], b: [f32; 4]| [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])];
        Some(Self::new(
            (self.t0, self.t1),
            self.near.min(other.near),
            (join(self.box0, other.box0), join(self.box1, other.box1)),
            self.slack.max(other.slack),
            (
                [self.min[0].min(other.min[0]), self.min[1].min(other.min[1])],
                [self.max[0].max(other.max[0]), self.max[1].max(other.max[1])],
            ),
        ))
    }

    /// The interval of `u = t - t0` in which the box's extent along `axis` (0: x,
    /// 1: y) reaches the fixed-point range `[lo, hi]`, intersected with `[l, h]`:
    /// two multiply-adds (the reciprocals are precomputed), for the rasterizer's
    /// per-row and per-pixel time intervals. Conservative (grown by the slack).
    #[inline]
    #[must_use]
    pub fn axis_times(&self, axis: usize, lo: f32, hi: f32, l: f32, h: f32) -> (f32, f32) {
        let (mut l, mut h) = (l, h);
        let m = self.slack;
        // Plain comparisons, not `min` and `max`: `l` and `h` start finite and a NaN
        // bound is never taken either way, in fewer instructions.
        // The box's low side: box0 + d u <= hi + m.
        let (d, c) = (self.dbox[axis], hi + m - self.box0[axis]);
        if d > 0.0 {
            let v = c * self.inv_dbox[axis];
            h = if v < h { v } else { h };
        } else if d < 0.0 {
            let v = c * self.inv_dbox[axis];
            l = if v > l { v } else { l };
        } else if c < 0.0 {
            h = -1.0;
        }
        // Its high side: box0 + d u >= lo - m.
        let (d, c) = (self.dbox[axis + 2], lo - m - self.box0[axis + 2]);
        if d > 0.0 {
            let v = c * self.inv_dbox[axis + 2];
            l = if v > l { v } else { l };
        } else if d < 0.0 {
            let v = c * self.inv_dbox[axis + 2];
            h = if v < h { v } else { h };
        } else if c > 0.0 {
            h = -1.0;
        }
        (l, h)
    }
}

/// One oriented edge function of a [`MovingTriangle`] as a polynomial in time, in
/// fixed-point units relative to the triangle's box corner `o`: for `q = p - o` and
/// `u = t - t0`, `E(q, u) = (g0 . q + k0) + u (g1 . q + k1) + u^2 c2`, positive
/// inside. It is the edge function of the *unsnapped* corners; the exact test snaps
/// them, which (with rounding) changes `E` by at most `margin`, so a sample with
/// `E > margin` on every edge is inside and one with `E < -margin` on any edge is
/// outside, exactly as the fixed-point test decides; only samples within `margin` of
/// an edge need it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct EdgePoly {
    g0: [f32; 2],
    k0: f32,
    g1: [f32; 2],
    k1: f32,
    c2: f32,
    margin: f32,
}

impl EdgePoly {
    #[inline]
    fn eval(&self, q: [f32; 2], u: f32) -> f32 {
        let c0 = self.g0[0] * q[0] + self.g0[1] * q[1] + self.k0;
        let c1 = self.g1[0] * q[0] + self.g1[1] * q[1] + self.k1;
        c0 + u * (c1 + u * self.c2)
    }

    /// The largest `g . q` over the rectangle `[x0, x1] x [y0, y1]` (relative).
    #[inline]
    fn max_over(g: [f32; 2], rect: [f32; 4]) -> f32 {
        g[0] * if g[0] > 0.0 { rect[2] } else { rect[0] } + g[1] * if g[1] > 0.0 { rect[3] } else { rect[1] }
    }

    /// The three edges (opposite corners 0, 1, 2), or `None` when the triangle's
    /// orientation may change (or it may degenerate) during the interval. `origin`
    /// and `size` are the fixed-point box of both ends (corner and extent).
    fn all(
        corners: &[LinearVertex; 3],
        start: &[Vec3; 3],
        dur: f32,
        origin: [i64; 2],
        size: [i64; 2],
    ) -> Option<[Self; 3]> {
        let s = f64::from(SUBPIXEL_SCALE);
        let dur = f64::from(dur);
        let o = [origin[0] as f64, origin[1] as f64];
        // Corners at t0 (relative) and velocities per unit of u, fixed-point units.
        let (mut a, mut v) = ([[0.0f64; 2]; 3], [[0.0f64; 2]; 3]);
        for i in 0..3 {
            let p = start[i];
            a[i] = [f64::from(p.x) * s - o[0], f64::from(p.y) * s - o[1]];
            v[i] = [f64::from(corners[i].velocity.x) * s, f64::from(corners[i].velocity.y) * s];
        }
        let cross = |p: [f64; 2], q: [f64; 2]| p[0] * q[1] - p[1] * q[0];
        let sub = |p: [f64; 2], q: [f64; 2]| [p[0] - q[0], p[1] - q[1]];
        // Twice the area over u: quadratic; its sign must hold on [0, dur].
        let (p, q, dp, dq) = (sub(a[1], a[0]), sub(a[2], a[0]), sub(v[1], v[0]), sub(v[2], v[0]));
        let (a0, a1, a2) = (cross(p, q), cross(p, dq) + cross(dp, q), cross(dp, dq));
        let area = |u: f64| a0 + u * (a1 + u * a2);
        // Snapping moves each corner coordinate by at most half a unit: an edge
        // function changes by at most half the edge's L1 length plus the L1 distance
        // from its corner to the sample, plus one; both are within the box (grown by
        // a pixel, where the samples tested lie). Then float rounding of f32
        // evaluation over magnitudes up to the box's squared size.
        let reach = (size[0] + size[1]) as f64 + 2.0 * s;
        let margin = 1.5 * reach + 2.0 + reach * reach * 4.0e-6;
        // The area keeps one sign, by three margins, at both ends and at its
        // extreme `a0 - a1^2 / (4 a2)` when that lies inside the interval (at
        // `-a1 / (2 a2)`): compared multiplied through by `4 a2`, without a division.
        let (begin, finish) = (a0, area(dur));
        let inside = a1 * a2 < 0.0 && (a1 + 2.0 * a2 * dur) * a2 > 0.0;
        let sign = if begin > 3.0 * margin && finish > 3.0 * margin {
            // A minimum inside (a2 > 0) must stay above too.
            if inside && a2 > 0.0 && 4.0 * a2 * (a0 - 3.0 * margin) <= a1 * a1 {
                return None;
            }
            1.0
        } else if begin < -3.0 * margin && finish < -3.0 * margin {
            // A maximum inside (a2 < 0) must stay below too.
            if inside && a2 < 0.0 && 4.0 * a2 * (a0 + 3.0 * margin) <= a1 * a1 {
                return None;
            }
            -1.0
        } else {
            return None;
        };
        let edge = |i: usize, j: usize| {
            let (pa, pb, va, vb) = (a[i], a[j], v[i], v[j]);
            let e0 = sub(pb, pa);
            let de = sub(vb, va);
            // E(q, u) = (e0 + de u) x (q - pa - va u)
            Self {
                g0: [(-e0[1] * sign) as f32, (e0[0] * sign) as f32],
                k0: ((e0[1] * pa[0] - e0[0] * pa[1]) * sign) as f32,
                g1: [(-de[1] * sign) as f32, (de[0] * sign) as f32],
                k1: ((de[1] * pa[0] - de[0] * pa[1] - cross(e0, va)) * sign) as f32,
                c2: (-cross(de, va) * sign) as f32,
                margin: margin as f32,
            }
        };
        Some([edge(1, 2), edge(2, 0), edge(0, 1)])
    }
}

impl MovingTriangle {
    /// The same triangle with corner opacities (see [`TriangleSetup::opacity`]).
    #[must_use]
    pub fn with_opacity(mut self, opacity: Option<[f32; 3]>) -> Self {
        self.opacity = opacity;
        self
    }

    /// The triangle with `corners` over `[t0, t1)`. `None` when a corner is
    /// non-finite, outside the guard band or not in front of the camera at either
    /// end (depth is then positive all the way between them), or `t1 < t0`.
    #[must_use]
    #[inline]
    pub fn new(corners: [LinearVertex; 3], t0: f32, t1: f32) -> Option<Self> {
        Self::viewed(corners, t0, t1, false, None)
    }

    /// [`Self::new`], seen through an orthographic projection when `orthographic`
    /// (see [`Self::orthographic`]) and with corner opacities (see
    /// [`Self::with_opacity`]): built in place, where the by-value builders copy the
    /// triangle (its 400-odd bytes showed in `perf` as `memmove`).
    #[must_use]
    #[inline]
    pub fn viewed(
        corners: [LinearVertex; 3],
        t0: f32,
        t1: f32,
        orthographic: bool,
        opacity: Option<[f32; 3]>,
    ) -> Option<Self> {
        if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
            return None;
        }
        let (mut start, mut end) = ([Vec3::ZERO; 3], [Vec3::ZERO; 3]);
        for i in 0..3 {
            (start[i], end[i]) = (corners[i].at(t0), corners[i].at(t1));
        }
        // One branch for all six corners (a branch per test was a quarter of the
        // setup's time), each corner's three tests at once: `-G < x < G`, `-G < y
        // < G`, `0 < z < inf`, which no NaN passes (in `callgrind`, 22 instructions
        // a corner as four scalar tests with `abs`).
        let (lo, hi) = (Vec3A::new(-GUARD_BAND, -GUARD_BAND, 0.0), Vec3A::new(GUARD_BAND, GUARD_BAND, f32::INFINITY));
        let mut inside = glam::BVec3A::TRUE;
        for p in start.iter().chain(&end) {
            let p = Vec3A::from(*p);
            inside &= p.cmpgt(lo) & p.cmplt(hi);
        }
        if !inside.all() {
            return None;
        }
        let mut ends = [[0i64; 2]; 6];
        for (e, p) in ends.iter_mut().zip(start.iter().chain(&end)) {
            *e = [to_fixed(p.x), to_fixed(p.y)];
        }
        let mut min = ends[0];
        let mut max = ends[0];
        for e in &ends[1..] {
            min = [min[0].min(e[0]), min[1].min(e[1])];
            max = [max[0].max(e[0]), max[1].max(e[1])];
        }
        // Plain loops and comparisons: the corners are finite here, so the
        // NaN-aware `min` and `max` and the array `map`s (which the compiler left as
        // calls) are not needed (`raster_moving/instances`: 13.3 M/s against 10.5).
        let (mut b0, mut b1) = ([f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY], [0.0; 4]);
        b1.copy_from_slice(&b0);
        let mut near = f32::INFINITY;
        for i in 0..3 {
            for (b, p) in [(&mut b0, start[i]), (&mut b1, end[i])] {
                let (x, y) = (p.x * SUBPIXEL_SCALE, p.y * SUBPIXEL_SCALE);
                b[0] = if x < b[0] { x } else { b[0] };
                b[1] = if y < b[1] { y } else { b[1] };
                b[2] = if x > b[2] { x } else { b[2] };
                b[3] = if y > b[3] { y } else { b[3] };
                near = if p.z < near { p.z } else { near };
            }
        }
        let mut extent = 0.0f32;
        for v in b0.iter().chain(&b1) {
            extent = if v.abs() > extent { v.abs() } else { extent };
        }
        let edges = EdgePoly::all(&corners, &start, t1 - t0, min, [max[0] - min[0], max[1] - min[1]]);
        let (mut x, mut y, mut dx, mut dy, mut z, mut dz, mut time) =
            ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for (i, c) in corners.iter().enumerate() {
            (x[i], y[i]) = (c.position.x * SUBPIXEL_SCALE, c.position.y * SUBPIXEL_SCALE);
            (dx[i], dy[i]) = (c.velocity.x * SUBPIXEL_SCALE, c.velocity.y * SUBPIXEL_SCALE);
            (z[i], dz[i], time[i]) = (c.position.z, c.velocity.z, c.time);
        }
        Some(Self {
            edges,
            x,
            y,
            dx,
            dy,
            z,
            dz,
            time,
            swept: SweptBox::new(
                (t0, t1),
                near * (1.0 - 1e-5),
                (b0, b1),
                2.0 + extent * (1.0 / (1 << 20) as f32),
                (min, max),
            ),
            affine: orthographic,
            ends,
            opacity,
        })
    }

    /// The same triangle seen through an orthographic projection (see
    /// [`TriangleSetup::orthographic`]).
    #[must_use]
    pub fn orthographic(mut self) -> Self {
        self.affine = true;
        self
    }

    /// Barycentrics and depth from raster-space barycentrics `s` and corner depths.
    #[inline]
    fn hit(&self, s: Vec3, z: Vec3) -> Option<Hit> {
        if self.affine {
            return Some(Hit { barycentrics: s, depth: s.dot(z) });
        }
        // Perspective-correct weights s_i / z_i, with one division.
        let weighted = s * Vec3::new(z.y * z.z, z.x * z.z, z.x * z.y);
        let sum = weighted.x + weighted.y + weighted.z;
        if sum.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        Some(Hit { barycentrics: weighted / sum, depth: z.x * z.y * z.z / sum })
    }

    /// The corners at shutter fraction `t` (raster pixels and depth).
    #[inline]
    #[must_use]
    pub fn at(&self, t: f32) -> [Vec3; 3] {
        [0, 1, 2].map(|i| {
            let d = t - self.time[i];
            Vec3::new(
                (self.x[i] + self.dx[i] * d) / SUBPIXEL_SCALE,
                (self.y[i] + self.dy[i] * d) / SUBPIXEL_SCALE,
                self.z[i] + self.dz[i] * d,
            )
        })
    }

    /// A conservative fixed-point x range of the triangle over its whole interval
    /// within the slab `y0 <= y <= y1`: the x extent of the convex hull of both ends
    /// in the slab, grown by one unit (see [`Self::hull`] to reuse the hull).
    #[must_use]
    pub fn row_span(&self, y0: i64, y1: i64) -> Option<(i64, i64)> {
        self.hull().row_span(y0, y1)
    }

    /// The convex hull of both ends' corners (every edge of the swept region's
    /// hull joins two of the six), for row spans that visit only its edges.
    #[must_use]
    pub fn hull(&self) -> Hull {
        Hull::of(&self.ends, self.swept.min, self.swept.max)
    }

    /// Both ends' fixed-point corners (the three at `t0`, then at `t1`).
    #[must_use]
    pub fn ends(&self) -> &[[i64; 2]; 6] {
        &self.ends
    }

    /// The shutter interval, within `[t0, t1]`, in which the triangle's box can
    /// reach the fixed-point rectangle `[x0, x1] x [y0, y1]` (a pixel), or `None`
    /// when it never does. Conservative: grown by the box's slack.
    #[inline]
    #[must_use]
    pub fn pixel_times(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> Option<(f32, f32)> {
        let (lo, hi) = self.axis_times(1, y0 as f32, y1 as f32, 0.0, self.swept.t1 - self.swept.t0);
        let (mut lo, mut hi) = self.axis_times(0, x0 as f32, x1 as f32, lo, hi);
        if lo > hi {
            return None;
        }
        if let Some(edges) = &self.edges {
            let dur = self.swept.t1 - self.swept.t0;
            let rect = [
                (x0 - self.swept.min[0]) as f32,
                (y0 - self.swept.min[1]) as f32,
                (x1 - self.swept.min[0]) as f32,
                (y1 - self.swept.min[1]) as f32,
            ];
            for e in edges {
                // E <= c0 + c1 u on the rectangle, u^2 c2 <= u dur max(c2, 0).
                let c0 = EdgePoly::max_over(e.g0, rect) + e.k0 + e.margin;
                let c1 = EdgePoly::max_over(e.g1, rect) + e.k1 + e.c2.max(0.0) * dur;
                if c1 > 0.0 {
                    lo = lo.max(-c0 / c1);
                } else if c1 < 0.0 {
                    hi = hi.min(-c0 / c1);
                } else if c0 < 0.0 {
                    return None;
                }
            }
            if lo > hi {
                return None;
            }
        }
        // Rounding of the divisions: a millionth of the shutter either side.
        (lo <= hi).then_some((self.swept.t0 + lo - 1e-6, self.swept.t0 + hi + 1e-6))
    }

    /// [`SweptBox::axis_times`] of the triangle's box.
    #[inline]
    #[must_use]
    pub fn axis_times(&self, axis: usize, lo: f32, hi: f32, l: f32, h: f32) -> (f32, f32) {
        self.swept.axis_times(axis, lo, hi, l, h)
    }

    /// Coverage of the fixed-point sample position `(x, y)` by the triangle as it is
    /// at shutter fraction `t`: the same fixed-point edge functions and top-left rule
    /// as [`TriangleSetup::test`], on the corners at `t`.
    #[inline]
    #[must_use]
    pub fn test(&self, x: i64, y: i64, t: f32) -> Option<Hit> {
        // Away from every edge the edge polynomials decide, as the exact test would.
        if let Some(edges) = &self.edges {
            let q = [(x - self.swept.min[0]) as f32, (y - self.swept.min[1]) as f32];
            let u = t - self.swept.t0;
            let w = [edges[0].eval(q, u), edges[1].eval(q, u), edges[2].eval(q, u)];
            if w[0] < -edges[0].margin || w[1] < -edges[1].margin || w[2] < -edges[2].margin {
                return None;
            }
            if w[0] > edges[0].margin && w[1] > edges[1].margin && w[2] > edges[2].margin {
                return self.inside_hit(w, t);
            }
            return self.test_edges(x, y, t);
        }
        // Outside the lerped box (grown against rounding): no hit.
        let (fx, fy) = (x as f32, y as f32);
        let u = t - self.swept.t0;
        let m = self.swept.slack;
        if fx < self.swept.box0[0] + self.swept.dbox[0] * u - m
            || fy < self.swept.box0[1] + self.swept.dbox[1] * u - m
            || fx > self.swept.box0[2] + self.swept.dbox[2] * u + m
            || fy > self.swept.box0[3] + self.swept.dbox[3] * u + m
        {
            return None;
        }
        self.test_edges(x, y, t)
    }

    /// [`Self::test`] of up to [`LANES`] samples at once: lane `l` (tested when bit
    /// `l` of `active` is set) is the fixed-point position `(x[l], y[l])` at shutter
    /// fraction `t[l]`. Calls `covered(l, hit)` for each covered lane, in lane order,
    /// with the hit [`Self::test`] gives.
    ///
    /// The edge polynomials are evaluated for all lanes together, branch-free, with
    /// the operations of [`Self::test`] in its order (so the same values), which the
    /// compiler turns into packed vector instructions (`mulps`/`addps` on x86-64).
    /// Only lanes that are not certainly outside go on, one by one, to the
    /// barycentrics or to the exact test.
    #[inline(never)]
    pub fn test_lanes(
        &self,
        x: &[i32; LANES],
        y: &[i32; LANES],
        t: &[f32; LANES],
        active: u32,
        mut covered: impl FnMut(usize, Hit),
    ) {
        // Positions relative to the box corner are exact in i32 while the corner is
        // within 2^29 units of the origin (samples lie within the guard band's 2^30).
        let near_origin = |v: i64| v.unsigned_abs() < 1 << 29;
        let edges = match &self.edges {
            Some(edges) if near_origin(self.swept.min[0]) && near_origin(self.swept.min[1]) => edges,
            _ => {
                for l in (0..LANES).filter(|l| active >> l & 1 != 0) {
                    if let Some(hit) = self.test(i64::from(x[l]), i64::from(y[l]), t[l]) {
                        covered(l, hit);
                    }
                }
                return;
            }
        };
        let (ox, oy) = (self.swept.min[0] as i32, self.swept.min[1] as i32);
        let mut w = [[0.0f32; LANES]; 3];
        for l in 0..LANES {
            let q = [x[l].wrapping_sub(ox) as f32, y[l].wrapping_sub(oy) as f32];
            let u = t[l] - self.swept.t0;
            for (wk, e) in w.iter_mut().zip(edges) {
                wk[l] = e.eval(q, u);
            }
        }
        // Per lane: 0 certainly outside, 1 certainly inside, 2 near an edge.
        let m = [edges[0].margin, edges[1].margin, edges[2].margin];
        let mut class = [0u8; LANES];
        for l in 0..LANES {
            let outside = (w[0][l] < -m[0]) | (w[1][l] < -m[1]) | (w[2][l] < -m[2]);
            let inside = (w[0][l] > m[0]) & (w[1][l] > m[1]) & (w[2][l] > m[2]);
            class[l] = u8::from(!outside) * (2 - u8::from(inside));
        }
        let mut todo = active;
        while todo != 0 {
            let l = todo.trailing_zeros() as usize;
            todo &= todo - 1;
            let hit = match class[l] {
                0 => None,
                1 => self.inside_hit([w[0][l], w[1][l], w[2][l]], t[l]),
                _ => self.test_edges(i64::from(x[l]), i64::from(y[l]), t[l]),
            };
            if let Some(hit) = hit {
                covered(l, hit);
            }
        }
    }

    /// The hit of a sample at time `t` certainly inside, from its edge polynomials'
    /// values `w` (as [`Self::test`] computes it).
    #[inline]
    fn inside_hit(&self, w: [f32; 3], t: f32) -> Option<Hit> {
        let d = [t - self.time[0], t - self.time[1], t - self.time[2]];
        let s3 = Vec3::new(w[0], w[1], w[2]) / (w[0] + w[1] + w[2]);
        let z = Vec3::new(self.z[0] + self.dz[0] * d[0], self.z[1] + self.dz[1] * d[1], self.z[2] + self.dz[2] * d[2]);
        self.hit(s3, z)
    }

    /// [`Self::test`] without the box rejection.
    #[inline]
    fn test_edges(&self, x: i64, y: i64, t: f32) -> Option<Hit> {
        let d = [t - self.time[0], t - self.time[1], t - self.time[2]];
        let corner = |i: usize| [snap(self.x[i] + self.dx[i] * d[i]), snap(self.y[i] + self.dy[i] * d[i])];
        let v = [corner(0), corner(1), corner(2)];
        let p = [x, y];
        let mut w = [edge(v[1], v[2], p), edge(v[2], v[0], p), edge(v[0], v[1], p)];
        let area = w[0] + w[1] + w[2];
        if area == 0 {
            return None;
        }
        let sign = if area > 0 { 1 } else { -1 };
        w = [w[0] * sign, w[1] * sign, w[2] * sign];
        if (w[0] | w[1] | w[2]) < 0 {
            return None;
        }
        // On an edge: the top-left rule, for the edge as a positive-area triangle
        // traverses it.
        if w[0] == 0 || w[1] == 0 || w[2] == 0 {
            for (i, (a, b)) in [(1, 2), (2, 0), (0, 1)].into_iter().enumerate() {
                let (a, b) = if sign > 0 { (v[a], v[b]) } else { (v[b], v[a]) };
                if w[i] == 0 && !is_top_left(a, b) {
                    return None;
                }
            }
        }
        let inv_area = 1.0 / (area * sign) as f32;
        let s3 = Vec3::new(w[0] as f32, w[1] as f32, w[2] as f32) * inv_area;
        let z = Vec3::new(self.z[0] + self.dz[0] * d[0], self.z[1] + self.dz[1] * d[1], self.z[2] + self.dz[2] * d[2]);
        self.hit(s3, z)
    }
}

/// A conservative fixed-point x range of the closed polygon `v` (in order) within
/// the slab `y0 <= y <= y1`, or `None` when it misses the slab: the extent of the
/// vertices inside the slab and of the edges' crossings of its borders, grown by one
/// unit against rounding and clamped to the box `min..max`.
fn polygon_span(v: &[[i64; 2]], min: [i64; 2], max: [i64; 2], y0: i64, y1: i64) -> Option<(i64, i64)> {
    if y1 < min[1] || y0 > max[1] {
        return None;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, a) in v.iter().enumerate() {
        if a[1] >= y0 && a[1] <= y1 {
            lo = lo.min(a[0] as f64);
            hi = hi.max(a[0] as f64);
        }
        let b = v[(i + 1) % v.len()];
        if a[1] == b[1] {
            continue;
        }
        for y in [y0, y1] {
            if y >= a[1].min(b[1]) && y <= a[1].max(b[1]) {
                let t = (y - a[1]) as f64 / (b[1] - a[1]) as f64;
                let x = a[0] as f64 + t * (b[0] - a[0]) as f64;
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    (lo <= hi).then(|| ((lo.floor() as i64 - 1).max(min[0]), (hi.ceil() as i64 + 1).min(max[0])))
}

#[inline]
fn edge(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Top edge: horizontal with the interior below (+Y down), i.e. pointing +X for a
/// positive-area triangle; left edge: pointing -Y (interior to its right).
#[inline]
fn is_top_left(a: [i64; 2], b: [i64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    dy < 0 || (dy == 0 && dx > 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The double-precision rounding gives the integers of truncating in single
    /// precision and comparing the remainder with a half, halves away from zero.
    #[test]
    fn snap_rounds_halves_away_from_zero() {
        let reference = |v: f32| {
            let t = v as i64;
            let frac = v - t as f32;
            t + i64::from(frac >= 0.5) - i64::from(frac <= -0.5)
        };
        let mut values = vec![0.0f32, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0.499_999_97, -0.499_999_97];
        for e in 0..31 {
            let p = (1u32 << e) as f32;
            for v in [p, p + 0.5, p - 0.5, p.next_up(), p.next_down(), p * 0.75 + 0.5] {
                values.extend([v, -v]);
            }
        }
        let mut x = 0x9e37_79b9u32;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let v = f32::from_bits(x);
            if v.is_finite() && v.abs() < GUARD_BAND * SUBPIXEL_SCALE {
                values.push(v);
            }
        }
        for v in values {
            assert_eq!(snap(v), reference(v), "{v}");
        }
        assert_eq!(snap(f32::NAN), 0);
    }

    fn v(x: f32, y: f32) -> Vec3 {
        Vec3::new(x, y, 1.0)
    }

    /// A pseudo-random stream: `next(scale)` is uniform in `[0, scale)`.
    fn uniform(seed: u32) -> impl FnMut(f32) -> f32 {
        let mut h = seed;
        move |scale| {
            h = crate::sampling::mix(h.wrapping_add(0x9e37_79b9));
            crate::sampling::unit(h) * scale
        }
    }

    /// A triangle whose corners move in straight lines over `[t0, t1)` between
    /// random points of a `size`-pixel square at `far` pixels from the origin.
    fn random_moving(
        next: &mut impl FnMut(f32) -> f32,
        far: f32,
        size: f32,
        t0: f32,
        t1: f32,
    ) -> Option<MovingTriangle> {
        let mut corner = || {
            let a = Vec3::new(far + next(size), far + next(size), 1.0 + next(1.0));
            let b = Vec3::new(far + next(size), far + next(size), 1.0 + next(1.0));
            LinearVertex { position: a, velocity: (b - a) / (t1 - t0), time: t0 }
        };
        MovingTriangle::new([corner(), corner(), corner()], t0, t1)
    }

    #[test]
    fn the_box_and_pixel_time_rejections_of_moving_triangles_are_conservative() {
        // Pseudo-random moving triangles and samples: neither the per-sample box
        // test nor the per-pixel time interval rejects what the edge functions accept.
        let mut next = uniform(1);
        for _ in 0..2000 {
            let far = if next(1.0) < 0.2 { 1.0e5 } else { 0.0 };
            let (t0, t1) = (next(0.5), 0.5 + next(0.5));
            let Some(m) = random_moving(&mut next, far, 8.0, t0, t1) else { continue };
            for _ in 0..64 {
                let (x, y, t) = (to_fixed(far + next(9.0)), to_fixed(far + next(9.0)), t0 + next(t1 - t0));
                let full = m.test_edges(x, y, t);
                let fast = m.test(x, y, t);
                assert_eq!(fast.is_some(), full.is_some(), "({x}, {y}) at {t}");
                if let (Some(a), Some(b)) = (fast, full) {
                    assert!((a.barycentrics - b.barycentrics).abs().max_element() < 1e-2, "{a:?} vs {b:?}");
                    assert!((a.depth - b.depth).abs() < 1e-2 * b.depth, "{a:?} vs {b:?}");
                }
                if full.is_some() {
                    let (px, py) = (x >> SUBPIXEL_BITS << SUBPIXEL_BITS, y >> SUBPIXEL_BITS << SUBPIXEL_BITS);
                    let (a, b) = m.pixel_times(px, py, px + 255, py + 255).expect("the pixel is reached");
                    assert!(a <= t && t <= b, "{t} outside {a}..{b}");
                }
            }
        }
    }

    #[test]
    fn lanes_give_exactly_what_one_sample_at_a_time_gives() {
        // Pseudo-random moving triangles (some beyond the range where lanes work in
        // i32, which fall back to one at a time) and blocks of samples in their boxes,
        // many near an edge, with random lanes switched off.
        let mut next = uniform(7);
        let (mut covered, mut compared) = (0, 0);
        for k in 0..2000 {
            let far = match k % 10 {
                0 => 3.0e6,
                1 => 1.0e5,
                _ => 0.0,
            };
            let (t0, t1) = (next(0.5), 0.5 + next(0.5));
            let Some(m) = random_moving(&mut next, far, 6.0, t0, t1) else { continue };
            for _ in 0..8 {
                let mut x = [0i32; LANES];
                let mut y = [0i32; LANES];
                let mut t = [0f32; LANES];
                for l in 0..LANES {
                    x[l] = (m.swept.min[0] + (next(1.0) * (m.swept.max[0] - m.swept.min[0] + 1) as f32) as i64) as i32;
                    y[l] = (m.swept.min[1] + (next(1.0) * (m.swept.max[1] - m.swept.min[1] + 1) as f32) as i64) as i32;
                    t[l] = t0 + next(t1 - t0);
                }
                let active = (next(1.0) * 256.0) as u32 | 1;
                let mut got = [None; LANES];
                m.test_lanes(&x, &y, &t, active, |l, hit| got[l] = Some(hit));
                for l in 0..LANES {
                    let expected =
                        if active >> l & 1 != 0 { m.test(i64::from(x[l]), i64::from(y[l]), t[l]) } else { None };
                    assert_eq!(got[l], expected, "lane {l}: ({}, {}) at {}", x[l], y[l], t[l]);
                    covered += usize::from(expected.is_some());
                    compared += 1;
                }
            }
        }
        // Enough of both outcomes to mean something.
        assert!(covered > compared / 20 && covered < compared / 2, "{covered} of {compared} covered");
    }

    #[test]
    fn shared_edge_sample_is_taken_exactly_once() {
        // Two triangles of a square split along its diagonal; samples on the diagonal,
        // on the outer edges and on the corners.
        let a = TriangleSetup::new([v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0)]).expect("valid");
        let b = TriangleSetup::new([v(0.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)]).expect("valid");
        for i in 0..=4 {
            let p = to_fixed(i as f32);
            let hits = a.test(p, p).is_some() as u32 + b.test(p, p).is_some() as u32;
            assert!(hits <= 1, "diagonal point {i} hit {hits} times");
            if i > 0 && i < 4 {
                assert_eq!(hits, 1, "interior diagonal point {i}");
            }
        }
    }

    #[test]
    fn top_left_rule_on_a_square() {
        let a = TriangleSetup::new([v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0)]).expect("valid");
        let b = TriangleSetup::new([v(0.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)]).expect("valid");
        let covered =
            |x: f32, y: f32| a.test(to_fixed(x), to_fixed(y)).is_some() || b.test(to_fixed(x), to_fixed(y)).is_some();
        assert!(covered(2.0, 0.0), "top edge included");
        assert!(covered(0.0, 2.0), "left edge included");
        assert!(!covered(2.0, 4.0), "bottom edge excluded");
        assert!(!covered(4.0, 2.0), "right edge excluded");
    }

    #[test]
    fn row_spans_contain_every_covered_sample() {
        let t = TriangleSetup::new([v(0.3, 0.2), v(7.7, 5.1), v(1.1, 6.6)]).expect("valid");
        for row in 0..8i64 {
            let (y0, y1) = (row * 256, row * 256 + 255);
            let span = t.row_span(y0, y1);
            for y in y0..=y1 {
                for x in (0..2048).step_by(3) {
                    if t.test(x, y).is_some() {
                        let (lo, hi) = span.expect("a covered row has a span");
                        assert!(x >= lo && x <= hi, "({x}, {y}) outside {lo}..{hi}");
                    }
                }
            }
        }
        assert!(t.row_span(-512, -1).is_none());
        // A thin diagonal sliver spans a few pixels per row, not its whole box.
        let sliver = TriangleSetup::new([v(0.0, 0.0), v(8.0, 8.0), v(0.5, 0.0)]).expect("valid");
        let (lo, hi) = sliver.row_span(4 * 256, 5 * 256 - 1).expect("crosses row 4");
        assert!(hi - lo < 2 * 256, "{lo}..{hi}");
    }

    #[test]
    fn hull_row_spans_equal_the_spans_over_every_pair_of_corners() {
        let mut h = 5u32;
        let mut next = |scale: f32| {
            h = crate::sampling::mix(h.wrapping_add(0x9e37_79b9));
            crate::sampling::unit(h) * scale
        };
        for _ in 0..500 {
            let (t0, t1) = (0.0, 1.0);
            let mut corner = || {
                let a = Vec3::new(next(12.0), next(12.0), 1.0);
                let b = Vec3::new(next(12.0), next(12.0), 1.0);
                LinearVertex { position: a, velocity: b - a, time: 0.0 }
            };
            let Some(m) = MovingTriangle::new([corner(), corner(), corner()], t0, t1) else { continue };
            let hull = m.hull();
            // Every pair of the six corners as a degenerate polygon: the hull's extent.
            let pairs = |y0: i64, y1: i64| {
                let mut span: Option<(i64, i64)> = None;
                for i in 0..6 {
                    for j in i..6 {
                        if let Some((a, b)) = polygon_span(&[m.ends[i], m.ends[j]], m.swept.min, m.swept.max, y0, y1) {
                            span = Some(span.map_or((a, b), |(c, d)| (c.min(a), d.max(b))));
                        }
                    }
                }
                span
            };
            for row in -1..14i64 {
                let (y0, y1) = (row * 256, row * 256 + 255);
                let (a, b) = (pairs(y0, y1), hull.row_span(y0, y1));
                match (a, b) {
                    (Some(a), Some(b)) => assert!((a.0 - b.0).abs() <= 1 && (a.1 - b.1).abs() <= 1, "{a:?} vs {b:?}"),
                    (a, b) => assert_eq!(a.is_some(), b.is_some(), "row {row}: {a:?} vs {b:?}"),
                }
            }
        }
    }

    #[test]
    fn orthographic_triangles_interpolate_affinely() {
        // Vertex 1 twice as far: orthographically the screen-space midpoint of edge
        // 0-1 is the true midpoint, at the mean depth.
        let corners = [Vec3::new(0.0, 0.0, 1.0), Vec3::new(8.0, 0.0, 2.0), Vec3::new(0.0, 8.0, 1.0)];
        let t = TriangleSetup::new(corners).expect("valid").orthographic();
        let h = t.test(to_fixed(4.0), to_fixed(0.0)).expect("top edge is inside");
        assert!((h.barycentrics.y - 0.5).abs() < 1e-5, "{:?}", h.barycentrics);
        assert!((h.depth - 1.5).abs() < 1e-5);
        let still = corners.map(LinearVertex::still);
        let m = MovingTriangle::new(still, 0.0, 1.0).expect("valid").orthographic();
        let h = m.test(to_fixed(4.0), to_fixed(1.0), 0.5).expect("inside");
        assert!((h.depth - 1.5).abs() < 1e-3, "{h:?}");
    }

    #[test]
    fn barycentrics_are_perspective_correct() {
        // Vertex 1 twice as far: at the screen-space midpoint of edge 0-1 the true
        // (perspective-correct) weight of vertex 1 is 1/3.
        let t = TriangleSetup::new([Vec3::new(0.0, 0.0, 1.0), Vec3::new(8.0, 0.0, 2.0), Vec3::new(0.0, 8.0, 1.0)])
            .expect("valid");
        let h = t.test(to_fixed(4.0), to_fixed(0.0)).expect("top edge is inside");
        assert!((h.barycentrics.y - 1.0 / 3.0).abs() < 1e-5, "{:?}", h.barycentrics);
        assert!((h.depth - 4.0 / 3.0).abs() < 1e-5);
    }

    #[test]
    fn winding_does_not_matter_and_degenerates_are_rejected() {
        let a = TriangleSetup::new([v(0.0, 0.0), v(4.0, 0.0), v(0.0, 4.0)]).expect("valid");
        let b = TriangleSetup::new([v(0.0, 0.0), v(0.0, 4.0), v(4.0, 0.0)]).expect("valid");
        let (x, y) = (to_fixed(1.0), to_fixed(2.0));
        let (ha, hb) = (a.test(x, y).expect("inside"), b.test(x, y).expect("inside"));
        assert!((ha.barycentrics - Vec3::new(hb.barycentrics.x, hb.barycentrics.z, hb.barycentrics.y)).length() < 1e-6);
        assert!(TriangleSetup::new([v(0.0, 0.0), v(1.0, 1.0), v(2.0, 2.0)]).is_none());
        assert!(TriangleSetup::new([v(0.0, 0.0), v(f32::NAN, 1.0), v(2.0, 0.0)]).is_none());
        assert!(TriangleSetup::new([v(0.0, 0.0), v(1e9, 1.0), v(2.0, 0.0)]).is_none());
    }

    #[test]
    fn moving_triangles_with_a_corner_outside_the_valid_range_at_either_end_are_rejected() {
        // A triangle moving 4 px to the right over [0, 1]; corner 1 is replaced by
        // `p` at time 0 moving with `d`, so it is `p + d` at the end.
        let moving = |p: Vec3, d: Vec3| {
            let corner = |q: Vec3, d: Vec3| LinearVertex { position: q, velocity: d, time: 0.0 };
            let step = Vec3::new(4.0, 0.0, 0.0);
            MovingTriangle::new(
                [corner(Vec3::new(1.0, 1.0, 2.0), step), corner(p, d), corner(Vec3::new(1.0, 5.0, 2.0), step)],
                0.0,
                1.0,
            )
        };
        let (p, step) = (Vec3::new(5.0, 1.0, 2.0), Vec3::new(4.0, 0.0, 0.0));
        assert!(moving(p, step).is_some());
        // Just inside the guard band at both ends, and at the end only.
        let edge = GUARD_BAND * 0.75;
        assert!(moving(Vec3::new(edge, 1.0, 2.0), Vec3::ZERO).is_some());
        let outside = [
            (Vec3::new(f32::NAN, 1.0, 2.0), step),
            (Vec3::new(5.0, f32::NAN, 2.0), step),
            (Vec3::new(5.0, 1.0, f32::NAN), step),
            (p, Vec3::new(f32::NAN, 0.0, 0.0)),
            (Vec3::new(GUARD_BAND, 1.0, 2.0), Vec3::ZERO),
            (Vec3::new(-GUARD_BAND, 1.0, 2.0), Vec3::ZERO),
            (Vec3::new(5.0, GUARD_BAND * 2.0, 2.0), Vec3::ZERO),
            (Vec3::new(5.0, -GUARD_BAND * 2.0, 2.0), Vec3::ZERO),
            // Leaves the guard band, or the camera's front, by the end only.
            (Vec3::new(edge, 1.0, 2.0), Vec3::new(edge, 0.0, 0.0)),
            (p, Vec3::new(0.0, 0.0, -2.0)),
            (Vec3::new(5.0, 1.0, 0.0), step),
            (Vec3::new(5.0, 1.0, -1.0), step),
            (Vec3::new(5.0, 1.0, f32::INFINITY), step),
            (p, Vec3::new(0.0, 0.0, f32::INFINITY)),
        ];
        for (p, d) in outside {
            assert!(moving(p, d).is_none(), "{p} moving {d}");
        }
    }
}
