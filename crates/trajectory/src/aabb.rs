//! Axis-aligned boxes.

use glam::Vec3;

/// An axis-aligned box. [`Aabb::EMPTY`] (min > max) contains nothing and is the
/// identity of [`Aabb::union`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box containing nothing.
    pub const EMPTY: Self = Self { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    /// The box containing one point.
    #[must_use]
    pub fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    /// The smallest box containing all `points` ([`Aabb::EMPTY`] for none).
    #[must_use]
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Self::EMPTY, Self::union_point)
    }

    /// This box grown to contain `p`.
    #[must_use]
    pub fn union_point(self, p: Vec3) -> Self {
        Self { min: self.min.min(p), max: self.max.max(p) }
    }

    /// The smallest box containing both.
    #[must_use]
    pub fn union(self, o: Self) -> Self {
        Self { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    /// This box grown by `d` (per axis, non-negative) on every side; empty stays empty.
    #[must_use]
    pub fn pad(self, d: Vec3) -> Self {
        if self.is_empty() {
            return self;
        }
        Self { min: self.min - d, max: self.max + d }
    }

    /// True when the box contains nothing.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// True when `p` is inside or on the boundary.
    #[must_use]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// True when `o` lies entirely inside (an empty `o` always does).
    #[must_use]
    pub fn contains_aabb(&self, o: &Self) -> bool {
        o.is_empty() || (self.contains(o.min) && self.contains(o.max))
    }

    /// The centre (meaningless for an empty box).
    #[must_use]
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// `max - min`, zero for an empty box.
    #[must_use]
    pub fn size(&self) -> Vec3 {
        if self.is_empty() { Vec3::ZERO } else { self.max - self.min }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_and_contains() {
        let b = Aabb::from_points([Vec3::ZERO, Vec3::new(1.0, -2.0, 3.0)]);
        assert!(b.contains(Vec3::new(0.5, -1.0, 3.0)));
        assert!(!b.contains(Vec3::new(0.5, 1.0, 3.0)));
        assert!(Aabb::EMPTY.is_empty());
        assert_eq!(Aabb::EMPTY.union(b), b);
        assert!(b.contains_aabb(&Aabb::EMPTY));
        assert_eq!(Aabb::EMPTY.pad(Vec3::ONE), Aabb::EMPTY);
        assert_eq!(b.size(), Vec3::new(1.0, 2.0, 3.0));
    }
}
