//! A banded LU factorization with partial pivoting (in the manner of
//! LAPACK's `dgbtrf`/`dgbtrs`), for the block-banded Newton systems of the
//! two-point boundary-value method.
//!
//! The matrix is equilibrated before it is factored — by the caller's
//! scaling of its equations and unknowns ([`BandedMatrix::set_scaling`]:
//! the boundary-value method's costates carry the cost's units), then its
//! rows and columns by powers of two to a largest entry in [1, 2), as
//! LAPACK's `dgbequb` — so the singularity test is relative to each row
//! and column, not to the matrix's largest entry.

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
    /// The equilibration: the factored matrix is `diag(rows) A diag(cols)`;
    /// the columns' maxima while it is computed.
    rows: Vec<f64>,
    cols: Vec<f64>,
    colmax: Vec<f64>,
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
            rows: vec![1.0; n],
            cols: vec![1.0; n],
            colmax: vec![0.0; n],
        }
    }

    /// Zeroes the matrix and its scaling (every row and column 1).
    pub(crate) fn clear(&mut self) {
        self.data.fill(0.0);
        self.rows.fill(1.0);
        self.cols.fill(1.0);
    }

    /// Scales row `i` by `row` and column `i` by `col` (powers of two
    /// scale exactly) before the equilibration: the caller's knowledge of
    /// the units of its equations and unknowns. Set after
    /// [`clear`](Self::clear), before [`factor`](Self::factor); the
    /// solution of [`solve`](Self::solve) is that of the unscaled matrix.
    pub(crate) fn set_scaling(&mut self, i: usize, row: f64, col: f64) {
        self.rows[i] = row;
        self.cols[i] = col;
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

    /// Applies the caller's scaling ([`set_scaling`](Self::set_scaling)),
    /// then equilibrates as LAPACK's `dgbequb`: every row, then every
    /// column, scaled by the power of two that brings its largest
    /// magnitude into `[1, 2)` (powers of two scale exactly); the products
    /// in `rows` and `cols`. `Singular` at a zero or non-finite row or
    /// column.
    fn equilibrate(&mut self) -> Result<(), Singular> {
        let (n, kl, ku, width) = (self.n, self.kl, self.ku, self.width);
        // rows (with the caller's scaling), noting the columns' maxima in
        // `colmax`: row i holds column j at offset j + kl − i
        let colmax = &mut self.colmax;
        colmax.fill(0.0);
        for i in 0..n {
            let (first, last) = (i.saturating_sub(kl), (i + ku).min(n - 1));
            let row = &mut self.data[i * width..(i + 1) * width];
            let at = first + kl - i;
            let entries = &mut row[at..=last + kl - i];
            let cols = &self.cols[first..=last];
            let ri = self.rows[i];
            let big = entries
                .iter()
                .zip(cols)
                .fold(0.0f64, |s, (a, c)| s.max((a * ri * c).abs()));
            let r = ri * recip_pow2(big).ok_or(Singular(i))?;
            self.rows[i] = r;
            for ((a, c), m) in entries.iter_mut().zip(cols).zip(&mut colmax[first..=last]) {
                *a *= r * c;
                *m = m.max(a.abs());
            }
        }
        // the columns' factors, into `colmax`
        for (j, (c, m)) in self.cols.iter_mut().zip(colmax.iter_mut()).enumerate() {
            *m = recip_pow2(*m).ok_or(Singular(j))?;
            *c *= *m;
        }
        for i in 0..n {
            let (first, last) = (i.saturating_sub(kl), (i + ku).min(n - 1));
            let row = &mut self.data[i * width + first + kl - i..=i * width + last + kl - i];
            for (a, m) in row.iter_mut().zip(&colmax[first..=last]) {
                *a *= m;
            }
        }
        Ok(())
    }

    /// Factorizes in place: `P R A C = L U` with the equilibration `R`, `C`.
    /// `Singular` where a pivot is below `1e-3 ε` (the equilibrated
    /// matrix's columns have largest entries in `[1, 2)`), or the matrix
    /// has a zero or non-finite row or column.
    pub(crate) fn factor(&mut self) -> Result<(), Singular> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        self.equilibrate()?;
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
            if best <= f64::EPSILON * 1e-3 || !best.is_finite() {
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
        // A x = b  ⇔  (R A C) (C⁻¹ x) = R b
        for (bi, r) in b.iter_mut().zip(&self.rows) {
            *bi *= r;
        }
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
        for (bj, c) in b.iter_mut().zip(&self.cols) {
            *bj *= c;
        }
    }
}

/// The power of two `r` with `v · r` in `[1, 2)`, from `v`'s exponent
/// bits; `None` for a `v` that is zero, subnormal, not finite, or whose
/// reciprocal power of two is not a normal number.
fn recip_pow2(v: f64) -> Option<f64> {
    if !(v.is_finite() && v.is_normal()) {
        return None;
    }
    // v = 2^(e − 1023) · 1.f; r = 2^(1023 − e) has biased exponent 2046 − e
    let e = (v.to_bits() >> 52) & 0x7ff;
    let biased = 2046u64.checked_sub(e).filter(|&b| b >= 1)?;
    Some(f64::from_bits(biased << 52))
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

    /// The system above with its rows and columns scaled by up to 1e±100
    /// (equations and unknowns in very different units): the rows' scales
    /// are the equilibration's to find, the columns' (the unknowns' units)
    /// the caller's to give; then it factors and solves as accurately.
    #[test]
    fn a_badly_scaled_system_solves_as_well_as_a_balanced_one() {
        let n = 7;
        let (kl, ku) = (2, 1);
        let row = [1e100, 1.0, 1e-100, 3e40, 1e-60, 1.0, 7e90];
        let col = [1e-90, 1e60, 1.0, 1e-100, 2e100, 1.0, 1e-30];
        for given in [false, true] {
            let mut a = BandedMatrix::new(n, kl, ku);
            let mut b = vec![0.0; n];
            // x = C⁻¹ x₀ with x₀ the solution of the balanced system
            let col = |j: usize| if given { col[j] } else { 1.0 };
            let x: Vec<f64> = (0..n).map(|j| (j as f64 - 2.0) / col(j)).collect();
            for i in 0..n {
                if given {
                    a.set_scaling(i, 1.0, 1.0 / col(i));
                }
                for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                    let v = if i == j && i == 0 {
                        0.0
                    } else {
                        ((i * 7 + j * 3) % 5) as f64 - 1.5
                    };
                    a.add(i, j, row[i] * v * col(j));
                    b[i] += row[i] * v * (j as f64 - 2.0);
                }
            }
            a.factor().unwrap();
            a.solve(&mut b);
            for j in 0..n {
                assert!((b[j] - x[j]).abs() <= 1e-12 / col(j), "{b:?} vs {x:?}");
            }
        }
        // a matrix singular in any scaling stays singular
        let mut s = BandedMatrix::new(2, 1, 1);
        for (i, j, v) in [(0, 0, 1e100), (0, 1, 2e100), (1, 0, 1e-100), (1, 1, 2e-100)] {
            s.add(i, j, v);
        }
        assert!(s.factor().is_err());
    }
}
