//! Sparse stencil tables: each row is a weighted sum of input points.

use glam::{DVec3, Vec3};

/// A sparse matrix in compressed rows: row `r` maps inputs to one output as
/// `sum(weight * input[index])`. Weights are `f64` so that composing many levels
/// loses nothing a `f32` point could show.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Stencil {
    offsets: Vec<usize>,
    indices: Vec<u32>,
    weights: Vec<f64>,
}

impl Stencil {
    pub(crate) fn new() -> Self {
        Self { offsets: vec![0], indices: Vec::new(), weights: Vec::new() }
    }

    /// The identity on `n` inputs.
    #[must_use]
    pub fn identity(n: usize) -> Self {
        let mut s = Self::new();
        for i in 0..n {
            s.push_row(&[(i as u32, 1.0)]);
        }
        s
    }

    /// Appends a row, merging repeated indices (in first-seen order) and dropping
    /// zero weights.
    pub(crate) fn push_row(&mut self, entries: &[(u32, f64)]) {
        let start = self.indices.len();
        for &(i, w) in entries {
            if w == 0.0 {
                continue;
            }
            match self.indices[start..].iter().position(|&j| j == i) {
                Some(k) => self.weights[start + k] += w,
                None => {
                    self.indices.push(i);
                    self.weights.push(w);
                }
            }
        }
        self.offsets.push(self.indices.len());
    }

    /// Number of rows (outputs).
    #[must_use]
    pub fn rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Row `r` as (input index, weight) pairs; empty past the last row.
    pub fn row(&self, r: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (a, b) = match (self.offsets.get(r), self.offsets.get(r + 1)) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (0, 0),
        };
        self.indices[a..b].iter().copied().zip(self.weights[a..b].iter().copied())
    }

    /// Every output for `input` (indices past its end count as the origin).
    #[must_use]
    pub fn apply(&self, input: &[Vec3]) -> Vec<Vec3> {
        let input: Vec<DVec3> = input.iter().map(|p| p.as_dvec3()).collect();
        self.apply_f64(&input).iter().map(|p| p.as_vec3()).collect()
    }

    /// [`Stencil::apply`] in double precision.
    #[must_use]
    pub fn apply_f64(&self, input: &[DVec3]) -> Vec<DVec3> {
        self.offsets
            .windows(2)
            .map(|w| {
                let mut sum = DVec3::ZERO;
                for (&i, &weight) in self.indices[w[0]..w[1]].iter().zip(&self.weights[w[0]..w[1]]) {
                    if let Some(p) = input.get(i as usize) {
                        sum += *p * weight;
                    }
                }
                sum
            })
            .collect()
    }

    /// `self` after `inner`: rows of `self` read `inner`'s outputs; the result reads
    /// `inner`'s inputs (`inputs` of them).
    #[must_use]
    pub fn compose(&self, inner: &Stencil, inputs: usize) -> Stencil {
        let mut out = Stencil::new();
        let mut acc = vec![0.0f64; inputs];
        let mut seen = vec![false; inputs];
        let mut touched: Vec<u32> = Vec::new();
        let mut row: Vec<(u32, f64)> = Vec::new();
        for r in 0..self.rows() {
            for (k, wk) in self.row(r) {
                for (i, wi) in inner.row(k as usize) {
                    let Some(slot) = acc.get_mut(i as usize) else { continue };
                    *slot += wk * wi;
                    if !seen[i as usize] {
                        seen[i as usize] = true;
                        touched.push(i);
                    }
                }
            }
            row.clear();
            for &i in &touched {
                row.push((i, acc[i as usize]));
                acc[i as usize] = 0.0;
                seen[i as usize] = false;
            }
            touched.clear();
            out.push_row(&row);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composition_is_matrix_product() {
        let mut a = Stencil::new();
        a.push_row(&[(0, 0.5), (1, 0.5)]);
        a.push_row(&[(1, 1.0), (1, 1.0)]);
        let mut b = Stencil::new();
        b.push_row(&[(0, 0.25), (1, 0.75)]);
        let c = b.compose(&a, 2);
        let row: Vec<_> = c.row(0).collect();
        assert_eq!(row, vec![(0, 0.125), (1, 0.125 + 1.5)]);
        let p = [Vec3::X, Vec3::Y];
        assert_eq!(c.apply(&p)[0], b.apply(&a.apply(&p))[0]);
        assert_eq!(Stencil::identity(3).apply(&[Vec3::ONE; 3]), vec![Vec3::ONE; 3]);
    }
}
