//! Sparse matrices in compressed-row form, stored as a struct of arrays.

use super::copy_into;
use crate::neighbours::BLOCK;
use rayon::prelude::*;

/// The largest matrix (stored entries) whose products sum four rows side
/// by side ([`CsrMatrix::rows_dot_interleaved`]). Measured on one core
/// (`benches/step.rs`, group `csr_product`, reports/performance.md): on
/// the exact projection's A, four rows took 0.54–0.73 of one row's time at
/// about 0.37 M entries (10 k particles) and 1.14–1.48 of it at about 2 M
/// (50 k), where
/// the matrix streams from memory and several streams at once are slower
/// than one. The bits are the same either way.
pub const INTERLEAVED_MAX_ENTRIES: usize = 1 << 20;

/// A sparse matrix in compressed-row form: row i holds the columns
/// `cols[row_ptr[i]..row_ptr[i + 1]]` (ascending) and their values at the
/// same places of `vals`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsrMatrix {
    /// Row offsets, length n + 1.
    pub row_ptr: Vec<usize>,
    /// Column of each entry, ascending within each row.
    pub cols: Vec<u32>,
    /// Value of each entry.
    pub vals: Vec<f64>,
}

impl CsrMatrix {
    /// Number of rows.
    pub fn n(&self) -> usize {
        self.row_ptr.len().saturating_sub(1)
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.cols.len()
    }

    /// The columns and values of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (s, e) = (self.row_ptr[i], self.row_ptr[i + 1]);
        (&self.cols[s..e], &self.vals[s..e])
    }

    /// The (column, value) entries of row `i`, in column order.
    #[inline]
    pub fn entries(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (c, v) = self.row(i);
        c.iter().zip(v).map(|(&c, &v)| (c as usize, v))
    }

    /// A_ii, or 0 when row `i` stores no diagonal entry.
    pub fn diagonal(&self, i: usize) -> f64 {
        self.entries(i).find(|e| e.0 == i).map_or(0.0, |e| e.1)
    }

    /// (A x)_i, summed in column order.
    #[inline]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (c, v) = self.row(i);
        c.iter().zip(v).map(|(&c, &v)| v * x[c as usize]).sum()
    }

    /// `out[k]` = [`CsrMatrix::row_dot`]`(first + k, x)`, with the same bits:
    /// by [`CsrMatrix::rows_dot_interleaved`] for a matrix of at most
    /// [`INTERLEAVED_MAX_ENTRIES`] entries, else one row at a time.
    #[inline]
    pub fn rows_dot(&self, first: usize, x: &[f64], out: &mut [f64]) {
        if self.nnz() <= INTERLEAVED_MAX_ENTRIES {
            self.rows_dot_interleaved(first, x, out);
        } else {
            for (k, o) in out.iter_mut().enumerate() {
                *o = self.row_dot(first + k, x);
            }
        }
    }

    /// [`CsrMatrix::rows_dot`] four rows side by side, with the same bits.
    ///
    /// One row's sum is a chain of dependent additions, which waits on the
    /// adder's latency. Four rows are summed side by side here, each still in
    /// column order from −0.0 (where `Iterator::sum` starts), so the four
    /// chains overlap and every sum keeps its bits. (Written out per row:
    /// an array of rows indexed in the inner loop keeps its bounds checks
    /// and was slower than one row at a time.)
    #[inline]
    pub fn rows_dot_interleaved(&self, first: usize, x: &[f64], out: &mut [f64]) {
        let mut quads = out.chunks_exact_mut(4);
        let mut r = first;
        for o in &mut quads {
            let rows = [
                self.row(r),
                self.row(r + 1),
                self.row(r + 2),
                self.row(r + 3),
            ];
            let common = rows.iter().map(|e| e.0.len()).min().unwrap_or(0);
            let (c0, v0) = (&rows[0].0[..common], &rows[0].1[..common]);
            let (c1, v1) = (&rows[1].0[..common], &rows[1].1[..common]);
            let (c2, v2) = (&rows[2].0[..common], &rows[2].1[..common]);
            let (c3, v3) = (&rows[3].0[..common], &rows[3].1[..common]);
            let mut acc = [-0.0f64; 4];
            for k in 0..common {
                acc[0] += v0[k] * x[c0[k] as usize];
                acc[1] += v1[k] * x[c1[k] as usize];
                acc[2] += v2[k] * x[c2[k] as usize];
                acc[3] += v3[k] * x[c3[k] as usize];
            }
            for (l, (c, v)) in rows.iter().enumerate() {
                for (&c, &v) in c[common..].iter().zip(&v[common..]) {
                    acc[l] += v * x[c as usize];
                }
            }
            o.copy_from_slice(&acc);
            r += 4;
        }
        for (k, o) in quads.into_remainder().iter_mut().enumerate() {
            *o = self.row_dot(r + k, x);
        }
    }

    /// y = A x, rows in parallel (each row sums in a fixed order).
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(BLOCK)
            .enumerate()
            .for_each(|(b, out)| self.rows_dot(b * BLOCK, x, out));
    }

    /// Empties the matrix and sets it up for rows appended by
    /// [`CsrMatrix::push_row`].
    pub fn clear(&mut self) {
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.cols.clear();
        self.vals.clear();
    }

    /// Makes this a copy of `other`, reusing the buffers.
    pub fn copy_from(&mut self, other: &CsrMatrix) {
        copy_into(&mut self.row_ptr, &other.row_ptr);
        copy_into(&mut self.cols, &other.cols);
        copy_into(&mut self.vals, &other.vals);
    }

    /// What breaks the compressed-row form with `columns` columns, if
    /// anything (row offsets from 0 to the entries, not decreasing; one
    /// value per column; columns ascending within each row and below
    /// `columns`): for a matrix read from a file.
    pub fn structure_error(&self, columns: usize) -> Option<String> {
        let (ptr, nnz) = (&self.row_ptr, self.cols.len());
        if ptr.first() != Some(&0) || ptr.last() != Some(&nnz) {
            return Some(format!(
                "row offsets {:?}..{:?} do not span the {nnz} entries",
                ptr.first(),
                ptr.last()
            ));
        }
        if self.vals.len() != nnz {
            return Some(format!("{} values for {nnz} columns", self.vals.len()));
        }
        if let Some(i) = ptr.windows(2).position(|w| w[0] > w[1]) {
            return Some(format!("row {i} ends before it starts"));
        }
        (0..self.n()).find_map(|i| {
            let (c, _) = self.row(i);
            let ascending = c.windows(2).all(|w| w[0] < w[1]);
            let inside = c.last().is_none_or(|&c| (c as usize) < columns);
            (!(ascending && inside))
                .then(|| format!("row {i}: columns not ascending or not below {columns}"))
        })
    }

    /// Appends a row of (column, value) entries, columns ascending.
    pub fn push_row(&mut self, row: &[(u32, f64)]) {
        self.cols.extend(row.iter().map(|e| e.0));
        self.vals.extend(row.iter().map(|e| e.1));
        self.row_ptr.push(self.cols.len());
    }
}

#[cfg(test)]
mod tests {
    use super::CsrMatrix;

    /// [[4, −1, 0], [−1, 4, −2], [0, −2, 5]] row by row.
    fn small() -> CsrMatrix {
        let mut a = CsrMatrix::default();
        a.clear();
        a.push_row(&[(0, 4.0), (1, -1.0)]);
        a.push_row(&[(0, -1.0), (1, 4.0), (2, -2.0)]);
        a.push_row(&[(1, -2.0), (2, 5.0)]);
        a
    }

    #[test]
    fn rows_and_products_of_a_small_known_matrix() {
        let a = small();
        assert_eq!((a.n(), a.nnz()), (3, 7));
        assert_eq!(a.row(1), (&[0u32, 1, 2][..], &[-1.0, 4.0, -2.0][..]));
        assert_eq!(
            [a.diagonal(0), a.diagonal(1), a.diagonal(2)],
            [4.0, 4.0, 5.0]
        );
        let x = [1.0, 2.0, 3.0];
        // By hand: 4 − 2 = 2, −1 + 8 − 6 = 1, −4 + 15 = 11.
        assert_eq!(
            [a.row_dot(0, &x), a.row_dot(1, &x), a.row_dot(2, &x)],
            [2.0, 1.0, 11.0]
        );
        let mut y = [0.0; 3];
        a.mul_vec(&x, &mut y);
        assert_eq!(y, [2.0, 1.0, 11.0]);
    }

    /// The four-row sums have the bits of the one-row sums, on rows of
    /// unequal lengths with terms of mixed sign and scale (where the order of
    /// additions shows in the last bits), an empty row among them, from
    /// first rows that leave remainders of every length.
    #[test]
    fn rows_summed_four_at_a_time_have_the_bits_of_one_row_sums() {
        let mut a = CsrMatrix::default();
        a.clear();
        let n = 23;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for i in 0..n {
            let len = if i == 5 { 0 } else { (next() % 40) as usize };
            let mut cols: Vec<u32> = (0..len).map(|_| (next() % n as u64) as u32).collect();
            cols.sort_unstable();
            cols.dedup();
            let row: Vec<(u32, f64)> = cols
                .iter()
                .map(|&c| {
                    let v = (next() % 2001) as f64 - 1000.0;
                    (c, v * 10f64.powi((next() % 17) as i32 - 8))
                })
                .collect();
            a.push_row(&row);
        }
        let x: Vec<f64> = (0..n).map(|k| 1.0 / (k as f64 + 0.3) - 0.7).collect();
        let one_row = |i: usize| a.row_dot(i, &x).to_bits();
        // A reordered sum differs somewhere in these rows, so the test can fail.
        let reordered = (0..n).any(|i| {
            let (c, v) = a.row(i);
            let back: f64 = c
                .iter()
                .zip(v)
                .rev()
                .map(|(&c, &v)| v * x[c as usize])
                .sum();
            back.to_bits() != one_row(i)
        });
        assert!(reordered);
        for first in [0, 1, 2, 3] {
            let mut out = vec![f64::NAN; n - first];
            a.rows_dot_interleaved(first, &x, &mut out);
            for (k, o) in out.iter().enumerate() {
                assert_eq!(o.to_bits(), one_row(first + k), "row {}", first + k);
            }
        }
        let mut y = vec![0.0; n];
        a.mul_vec(&x, &mut y);
        assert!(y.iter().enumerate().all(|(i, v)| v.to_bits() == one_row(i)));
    }

    #[test]
    fn a_row_without_a_diagonal_entry_has_diagonal_zero() {
        let mut a = CsrMatrix::default();
        a.clear();
        a.push_row(&[(1, 3.0)]);
        a.push_row(&[]);
        assert_eq!(a.diagonal(0), 0.0);
        assert_eq!(a.diagonal(1), 0.0);
        let mut y = [7.0; 2];
        a.mul_vec(&[1.0, 2.0], &mut y);
        assert_eq!(y, [6.0, 0.0]);
    }
}
