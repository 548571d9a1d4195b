//! Rows of varying length, filled in parallel and kept between steps
//! without reallocating: the rows of Ĝ and of ĜᵀĜ in the exact projection,
//! whose lengths follow the particles and wander from step to step.

use crate::linsolve::room;
use crate::neighbours::BLOCK;
use rayon::prelude::*;

/// [`BLOCK`] rows: their entries one after another, and where each ends.
#[derive(Debug, Clone)]
struct Block<T> {
    data: Vec<T>,
    ends: Vec<usize>,
    /// The row being filled.
    scratch: Vec<T>,
}

/// Rows stored by blocks of [`BLOCK`] rows, one buffer per block: blocks
/// fill in parallel, each row by one sequential call, so the entries do
/// not depend on the thread count; buffers grow with slack and are reused.
#[derive(Debug, Clone)]
pub(crate) struct BlockRows<T> {
    blocks: Vec<Block<T>>,
    n: usize,
}

impl<T> Default for BlockRows<T> {
    /// No rows.
    fn default() -> Self {
        Self {
            blocks: Vec::new(),
            n: 0,
        }
    }
}

impl<T: Copy + Send + Sync> BlockRows<T> {
    /// Sets `n` rows, row i being what `fill(i, row)` leaves in `row`
    /// (handed over empty).
    pub(crate) fn fill(&mut self, n: usize, fill: impl Fn(usize, &mut Vec<T>) + Sync) {
        // A slice of zero-sized values allocates nothing.
        let mut none = vec![(); n];
        self.fill_with(&mut none, |i, row, _| fill(i, row));
    }

    /// Sets one row per element of `side`, row i being what
    /// `fill(i, row, &mut side[i])` leaves in `row` (handed over empty); the
    /// call may also write its row's `side[i]`.
    pub(crate) fn fill_with<S: Send>(
        &mut self,
        side: &mut [S],
        fill: impl Fn(usize, &mut Vec<T>, &mut S) + Sync,
    ) {
        let n = side.len();
        self.n = n;
        let nb = n.div_ceil(BLOCK);
        if self.blocks.len() < nb {
            self.blocks.resize_with(nb, || Block {
                data: Vec::new(),
                ends: Vec::new(),
                scratch: Vec::new(),
            });
        }
        self.blocks[..nb]
            .par_iter_mut()
            .zip(side.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (blk, side))| {
                blk.data.clear();
                blk.ends.clear();
                for (k, s) in side.iter_mut().enumerate() {
                    blk.scratch.clear();
                    fill(b * BLOCK + k, &mut blk.scratch, s);
                    let len = blk.data.len() + blk.scratch.len();
                    room(&mut blk.data, len);
                    blk.data.extend_from_slice(&blk.scratch);
                    blk.ends.push(blk.data.len());
                }
            });
    }

    /// Number of rows.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    fn span(&self, i: usize) -> (usize, usize, usize) {
        let (b, k) = (i / BLOCK, i % BLOCK);
        let ends = &self.blocks[b].ends;
        (b, if k == 0 { 0 } else { ends[k - 1] }, ends[k])
    }

    /// Row `i`.
    #[inline]
    pub(crate) fn row(&self, i: usize) -> &[T] {
        let (b, s, e) = self.span(i);
        &self.blocks[b].data[s..e]
    }

    /// `f` on every entry of every row, blocks in parallel.
    pub(crate) fn for_each_entry_mut(&mut self, f: impl Fn(&mut T) + Sync) {
        let nb = self.n.div_ceil(BLOCK);
        self.blocks[..nb]
            .par_iter_mut()
            .for_each(|blk| blk.data.iter_mut().for_each(&f));
    }

    /// The rows in order.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &[T]> + '_ {
        (0..self.n).map(move |i| self.row(i))
    }
}

#[cfg(test)]
mod tests {
    use super::{BlockRows, BLOCK};

    #[test]
    fn rows_of_every_length_across_blocks_come_back_as_filled() {
        let mut rows = BlockRows::<u32>::default();
        let n = 2 * BLOCK + 7;
        let make = |i: usize| {
            (0..(i % 5) as u32)
                .map(|k| k + i as u32)
                .collect::<Vec<_>>()
        };
        rows.fill(n, |i, r| r.extend(make(i)));
        assert_eq!(rows.len(), n);
        for i in 0..n {
            assert_eq!(rows.row(i), make(i).as_slice(), "row {i}");
        }
        // Fewer rows the second time: the rest is gone, the rows are new.
        rows.fill(BLOCK + 1, |i, r| r.push(7 * i as u32));
        assert_eq!(rows.len(), BLOCK + 1);
        assert_eq!(rows.iter().count(), BLOCK + 1);
        assert_eq!(rows.row(BLOCK), &[7 * BLOCK as u32]);
        // Every entry of the rows in use is changed in place, and only those.
        rows.for_each_entry_mut(|e| *e += 1);
        for i in 0..=BLOCK {
            assert_eq!(rows.row(i), &[7 * i as u32 + 1], "row {i}");
        }
    }
}
