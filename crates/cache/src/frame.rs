//! The frame-wide shading cache: every node shaded at most once per frame, whichever
//! bucket or thread asks first.
//!
//! A node is named by a [`NodeKey`], a 64-bit name that the renderer derives from
//! what the node's colour depends on: a mesh vertex shared by its triangles, a
//! dyadic position on an edge shared by two triangles, or a position inside one
//! triangle. Two triangles that name a node alike share its colour, so the key must
//! say everything the colour depends on, and the shader must compute the colour from
//! the key alone (not from whichever triangle asked): then a colour never depends on
//! which thread or bucket shaded it, and neither does the image.
//!
//! Concurrency: the store is split into shards, each a mutex over a hash map. The
//! first caller of a key marks it *pending*, shades it without holding the lock and
//! publishes the colour; a caller that finds a pending key waits for it (rare: both
//! threads must want the same node at the same moment). So each key is shaded
//! exactly once, and [`FrameCache::nodes_shaded`] is the number of distinct keys:
//! identical for every thread count.
//!
//! Memory: [`FrameCache::bytes`] counts the entries' storage as allocated (the hash
//! maps' capacity times key, value and control byte), which grows with the number
//! of distinct visible nodes, never with the triangle count.
//!
//! ```
//! use streak_cache::{FrameCache, NodeKey};
//! let cache = FrameCache::<f32>::new();
//! let key = NodeKey::vertex(42);
//! assert_eq!(cache.get_or_shade(key, || 0.5), 0.5);
//! assert_eq!(cache.get_or_shade(key, || unreachable!("shaded once")), 0.5);
//! assert_eq!(cache.nodes_shaded(), 1);
//! ```

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::Mutex;

/// The name of a shading node within one frame.
///
/// Layout (high to low bits): a 2-bit kind, then
/// - vertex: a 62-bit global vertex id;
/// - edge: a 30-bit edge id and a 16-bit position along it (see [`NodeKey::edge`]);
/// - face: a 30-bit triangle id and two 16-bit positions (see [`NodeKey::face`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeKey(u64);

/// Positions along edges and inside faces are multiples of `1 / POSITION_SCALE`:
/// every node of a level up to 16 (2^15 segments per edge) is exact.
pub const POSITION_SCALE: u32 = 1 << 15;

/// The largest edge or triangle id a key can hold.
pub const MAX_ID: u32 = (1 << 30) - 1;

impl NodeKey {
    const KIND_SHIFT: u32 = 62;

    /// A vertex shared by every triangle that uses it.
    #[must_use]
    pub const fn vertex(global_vertex: u64) -> Self {
        Self(global_vertex & ((1 << Self::KIND_SHIFT) - 1))
    }

    /// The node at `position / POSITION_SCALE` of the way along edge `edge`, measured
    /// from the edge's canonical first vertex (for example its lower vertex id), so
    /// that both triangles sharing the edge name it alike. `None` when `edge` is above
    /// [`MAX_ID`] or the position is not strictly inside the edge.
    #[must_use]
    pub const fn edge(edge: u32, position: u32) -> Option<Self> {
        if edge > MAX_ID || position == 0 || position >= POSITION_SCALE {
            return None;
        }
        Some(Self((1 << Self::KIND_SHIFT) | ((edge as u64) << 16) | position as u64))
    }

    /// A node of one triangle only, at grid position `(i, j)` in units of
    /// `1 / POSITION_SCALE` (barycentrics `(1 - (i + j), i, j) / POSITION_SCALE`), or
    /// the triangle's centroid for `(u16::MAX, u16::MAX)`. `None` when `triangle` is
    /// above [`MAX_ID`] or a position does not fit in 16 bits.
    #[must_use]
    pub const fn face(triangle: u32, i: u32, j: u32) -> Option<Self> {
        if triangle > MAX_ID || i > 0xffff || j > 0xffff {
            return None;
        }
        Some(Self((2 << Self::KIND_SHIFT) | ((triangle as u64) << 32) | ((i as u64) << 16) | j as u64))
    }

    /// The 64-bit name.
    #[must_use]
    pub const fn get(self) -> u64 {
        self.0
    }
}

/// A cheap multiplicative hasher for keys that are already unique integers (node
/// keys).
#[derive(Debug, Default, Clone, Copy)]
pub struct KeyHasher(u64);

/// A map from node keys ([`NodeKey::get`]) with [`KeyHasher`]: for a caller's own
/// memo of nodes it has looked up (a bucket's, which asks for a node shared by
/// neighbouring triangles once per triangle).
pub type NodeMap<V> = HashMap<u64, V, BuildHasherDefault<KeyHasher>>;

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        }
    }

    fn write_u64(&mut self, x: u64) {
        let x = (x ^ (x >> 31)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        self.0 = x ^ (x >> 29);
    }
}

#[derive(Debug, Clone, Copy)]
enum Entry<C> {
    Pending,
    Ready(C),
}

type Shard<C> = HashMap<u64, Entry<C>, BuildHasherDefault<KeyHasher>>;

/// Shards: enough that two threads rarely want the same lock at once.
const SHARDS: usize = 64;

/// The frame-wide store of node colours.
#[derive(Debug)]
pub struct FrameCache<C> {
    shards: Vec<Mutex<Shard<C>>>,
}

impl<C: Copy> Default for FrameCache<C> {
    fn default() -> Self {
        Self::new()
    }
}

impl<C: Copy> FrameCache<C> {
    /// An empty cache.
    #[must_use]
    pub fn new() -> Self {
        Self { shards: (0..SHARDS).map(|_| Mutex::new(Shard::default())).collect() }
    }

    fn shard(&self, key: NodeKey) -> &Mutex<Shard<C>> {
        let mut h = KeyHasher::default();
        h.write_u64(key.0);
        // Middle bits: a shard's map takes its buckets from the low bits and its
        // tags from the top seven, so a shard chosen by the top bits would give all
        // its keys nearly the same tag (every probe then compares many keys).
        &self.shards[(h.finish() >> 32) as usize % SHARDS]
    }

    /// The colour of `key`, calling `shade` to compute it if no caller has yet. Each
    /// key is shaded exactly once per cache, even when threads ask at the same time
    /// (the later ones wait for the first).
    pub fn get_or_shade(&self, key: NodeKey, shade: impl FnOnce() -> C) -> C {
        let shard = self.shard(key);
        loop {
            {
                // A poisoned shard means a shader panicked on another thread; the
                // entries are still consistent (a pending entry is only ever
                // replaced by a ready one), so keep going.
                let mut map = shard.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                match map.get(&key.0) {
                    Some(Entry::Ready(c)) => return *c,
                    Some(Entry::Pending) => {}
                    None => {
                        map.insert(key.0, Entry::Pending);
                        break;
                    }
                }
            }
            std::thread::yield_now();
        }
        let colour = shade();
        shard.lock().unwrap_or_else(std::sync::PoisonError::into_inner).insert(key.0, Entry::Ready(colour));
        colour
    }

    /// The colour of `key` if it has been shaded.
    #[must_use]
    pub fn get(&self, key: NodeKey) -> Option<C> {
        match self.shard(key).lock().unwrap_or_else(std::sync::PoisonError::into_inner).get(&key.0) {
            Some(Entry::Ready(c)) => Some(*c),
            _ => None,
        }
    }

    /// Distinct nodes shaded (or being shaded).
    #[must_use]
    pub fn nodes_shaded(&self) -> u64 {
        self.shards.iter().map(|s| s.lock().unwrap_or_else(std::sync::PoisonError::into_inner).len() as u64).sum()
    }

    /// Bytes the entries hold, as allocated: capacity x (key + entry + one control
    /// byte) per shard.
    #[must_use]
    pub fn bytes(&self) -> usize {
        let per_entry = size_of::<u64>() + size_of::<Entry<C>>() + 1;
        self.shards
            .iter()
            .map(|s| s.lock().unwrap_or_else(std::sync::PoisonError::into_inner).capacity() * per_entry)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    #[test]
    fn keys_of_different_kinds_never_collide() {
        let v = NodeKey::vertex(5);
        let e = NodeKey::edge(5, 1).expect("valid");
        let f = NodeKey::face(5, 0, 1).expect("valid");
        assert!(v != e && e != f && v != f);
        assert!(NodeKey::edge(5, 0).is_none() && NodeKey::edge(5, POSITION_SCALE).is_none());
        assert!(NodeKey::edge(MAX_ID + 1, 3).is_none());
        assert!(NodeKey::face(MAX_ID + 1, 0, 0).is_none());
    }

    #[test]
    fn every_key_is_shaded_exactly_once_across_threads() {
        let cache = FrameCache::<u32>::new();
        let calls = AtomicU32::new(0);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for k in 0..2000u64 {
                        let c = cache.get_or_shade(NodeKey::vertex(k % 500), || {
                            calls.fetch_add(1, Ordering::Relaxed);
                            (k % 500) as u32 * 3
                        });
                        assert_eq!(c, (k % 500) as u32 * 3);
                    }
                });
            }
        });
        assert_eq!(calls.load(Ordering::Relaxed), 500);
        assert_eq!(cache.nodes_shaded(), 500);
        assert!(cache.bytes() >= 500 * (8 + 8));
        assert_eq!(cache.get(NodeKey::vertex(7)), Some(21));
        assert_eq!(cache.get(NodeKey::vertex(700)), None);
    }
}
