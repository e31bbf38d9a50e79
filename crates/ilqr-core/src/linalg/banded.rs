//! A banded LU factorization with partial pivoting (in the manner of
//! LAPACK's `dgbtrf`/`dgbtrs`), for the block-banded Newton systems of the
//! two-point boundary-value method.

/// A square matrix of order `n` with `kl` sub- and `ku` super-diagonals,
/// stored by rows with room for the fill-in that pivoting creates: row `i`
/// holds columns `i − kl ..= i + kl + ku`.
#[derive(Debug, Clone)]
pub(crate) struct BandedMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    data: Vec<f64>,
    pivots: Vec<usize>,
}

/// The matrix is singular to working precision at this column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Singular(pub usize);

impl BandedMatrix {
    pub(crate) fn new(n: usize, kl: usize, ku: usize) -> Self {
        let width = 2 * kl + ku + 1;
        Self {
            n,
            kl,
            ku,
            width,
            data: vec![0.0; n * width],
            pivots: vec![0; n],
        }
    }

    pub(crate) fn clear(&mut self) {
        self.data.fill(0.0);
    }

    fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(j + self.kl >= i && j <= i + self.kl + self.ku);
        i * self.width + (j + self.kl - i)
    }

    /// Adds `v` to entry `(i, j)`, which must lie within the original band
    /// (`i − kl ≤ j ≤ i + ku`).
    pub(crate) fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(
            j + self.kl >= i && j <= i + self.ku,
            "({i}, {j}) outside the band"
        );
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// Factorizes in place: `P A = L U`.
    pub(crate) fn factor(&mut self) -> Result<(), Singular> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let scale = self.data.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for j in 0..n {
            let last_row = (j + kl).min(n - 1);
            let last_col = (j + kl + ku).min(n - 1);
            // pivot search in column j
            let mut p = j;
            let mut best = self.data[self.idx(j, j)].abs();
            for i in j + 1..=last_row {
                let v = self.data[self.idx(i, j)].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best <= f64::EPSILON * scale * 1e-3 || !best.is_finite() {
                return Err(Singular(j));
            }
            self.pivots[j] = p;
            if p != j {
                for c in j..=last_col {
                    let (a, b) = (self.idx(j, c), self.idx(p, c));
                    self.data.swap(a, b);
                }
            }
            let d = self.data[self.idx(j, j)];
            for i in j + 1..=last_row {
                let f = self.data[self.idx(i, j)] / d;
                let ij = self.idx(i, j);
                self.data[ij] = f;
                if f != 0.0 {
                    for c in j + 1..=last_col {
                        let jc = self.data[self.idx(j, c)];
                        let ic = self.idx(i, c);
                        self.data[ic] -= f * jc;
                    }
                }
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place after [`factor`](Self::factor).
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        for j in 0..n {
            b.swap(j, self.pivots[j]);
            let last_row = (j + kl).min(n - 1);
            for i in j + 1..=last_row {
                b[i] -= self.data[self.idx(i, j)] * b[j];
            }
        }
        for j in (0..n).rev() {
            let last_col = (j + kl + ku).min(n - 1);
            let mut s = b[j];
            for c in j + 1..=last_col {
                s -= self.data[self.idx(j, c)] * b[c];
            }
            b[j] = s / self.data[self.idx(j, j)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_banded_system_that_needs_pivoting() {
        // tridiagonal-plus with a zero leading pivot
        let n = 7;
        let (kl, ku) = (2, 1);
        let mut a = BandedMatrix::new(n, kl, ku);
        let mut dense = vec![0.0; n * n];
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = if i == j && i == 0 {
                    0.0
                } else {
                    ((i * 7 + j * 3) % 5) as f64 - 1.5
                };
                a.add(i, j, v);
                dense[i * n + j] = v;
            }
        }
        let x: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| dense[i * n + j] * x[j]).sum())
            .collect();
        a.factor().unwrap();
        a.solve(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12, "{b:?} vs {x:?}");
        }
    }
}
