//! The exact projection (`docs/method.md` §4): GᵀG p = b with G = −Dᵀ the
//! negative adjoint of the moment-corrected divergence D (§4.1–4.2), so
//! that the correction is the orthogonal projection of u* and never adds
//! kinetic energy (§4.6). See [`super::Projection::Exact`].
//!
//! The assembly works with Ĝ = G n0 / d. Ĝ maps the unknown pressures to
//! the gradients at the fluid particles: row i holds M_j⁻¹ a_ij for each
//! neighbour j with pressure and M_i⁻¹ Σ_j a_ij (every neighbour) for i
//! itself. A dummy's entries go to its wall particle's column, and its
//! offset ρ g Δy to the known part Ĥ (§4.3). The right-hand side is the
//! divergence the correction u′ = −(Δt/ρ) G p must have, times
//! (ρ/Δt)(n0/d)², minus ĜᵀĤ, since D u′ = (Δt/ρ) GᵀG p with D = −Gᵀ:
//! −D u* + γ max(0, n^k − n0)/(n0 Δt) (§4.4). The divergence of a wall
//! particle includes that of its dummies.

use super::block_rows::BlockRows;
use super::{Assembly, PpeInput, PressureProjection};
use crate::config::ppe::{DensityExcess, StabilisationOperator};
use crate::kernel::Kernel;
use crate::linsolve::{set_len_for_overwrite, CsrMatrix};
use crate::neighbours::{par_fill_rows, NeighbourList};
use crate::operators::{moment_correction, Operators, DIM};
use crate::particles::{Kind, Particles};
use crate::Vec2;
use nalgebra::{Matrix2, Matrix3, Vector3};
use rayon::prelude::*;

/// Columns of a row-stored operator (Ĝ, or R of §4.5) in compressed form:
/// column u holds the entries `entries[ptr[u]..ptr[u + 1]]`, rows
/// ascending, each (row i, the entry's place in row i, value). The place is
/// where row i's columns from u on start, so the upper triangle of the
/// normal matrix needs no search.
#[derive(Debug, Clone)]
struct Columns<T = Vec2> {
    ptr: Vec<usize>,
    entries: Vec<(u32, u32, T)>,
}

impl<T> Default for Columns<T> {
    fn default() -> Self {
        Self {
            ptr: Vec::new(),
            entries: Vec::new(),
        }
    }
}

impl<T: Copy + Default + Send + Sync> Columns<T> {
    /// Column `u`.
    #[inline]
    fn col(&self, u: usize) -> &[(u32, u32, T)] {
        &self.entries[self.ptr[u]..self.ptr[u + 1]]
    }

    /// The columns in order.
    fn iter(&self) -> impl Iterator<Item = &[(u32, u32, T)]> + '_ {
        (0..self.ptr.len().saturating_sub(1)).map(move |u| self.col(u))
    }

    /// The columns of `rows` (m columns, each row's columns ascending): for
    /// each, the rows that use it in ascending order, with the entry's place
    /// in its row; `cursor` is scratch. Ranges of columns are counted and
    /// filled in parallel; where an entry goes depends on the pattern alone,
    /// so the result does not depend on the thread count.
    fn transpose_of(&mut self, rows: &BlockRows<(u32, T)>, m: usize, cursor: &mut Vec<usize>) {
        debug_assert!(rows.iter().all(|r| r.windows(2).all(|w| w[0].0 < w[1].0)));
        let wanted = if rayon::current_num_threads() > 1 {
            COLUMN_RANGES
        } else {
            1
        };
        // Columns per range; the last range may be shorter.
        let len = m.div_ceil(wanted).max(1);
        self.ptr.clear();
        self.ptr.resize(m + 1, 0);
        self.ptr[1..]
            .par_chunks_mut(len)
            .enumerate()
            .for_each(|(k, count)| {
                let lo = k * len;
                for_each_in_columns(rows, lo, lo + count.len(), |_, _, u, _| count[u - lo] += 1);
            });
        for u in 0..m {
            self.ptr[u + 1] += self.ptr[u];
        }
        set_len_for_overwrite(&mut self.entries, self.ptr[m], (0, 0, T::default()));
        cursor.clear();
        cursor.extend_from_slice(&self.ptr[..m]);
        fill_columns(
            rows,
            &self.ptr,
            len,
            0..m.div_ceil(len),
            &mut self.entries[..],
            cursor,
        );
    }
}

/// Columns counted and filled per range in [`Columns::transpose_of`] when
/// more than one thread runs.
const COLUMN_RANGES: usize = 16;

/// `f(i, k, u, v)` for every entry k = (u, v) of row i of `rows` with u in
/// `lo..hi`, rows ascending; each row's columns are ascending.
fn for_each_in_columns<T: Copy + Send + Sync>(
    rows: &BlockRows<(u32, T)>,
    lo: usize,
    hi: usize,
    mut f: impl FnMut(usize, usize, usize, T),
) {
    for (i, row) in rows.iter().enumerate() {
        let (Some(first), Some(last)) = (row.first(), row.last()) else {
            continue;
        };
        if (first.0 as usize) >= hi || (last.0 as usize) < lo {
            continue;
        }
        // Rows lie mostly inside one range: search only where they cross it.
        let s = if (first.0 as usize) >= lo {
            0
        } else {
            row.partition_point(|e| (e.0 as usize) < lo)
        };
        let e = if (last.0 as usize) < hi {
            row.len()
        } else {
            row.partition_point(|e| (e.0 as usize) < hi)
        };
        for (k, &(u, v)) in row.iter().enumerate().take(e).skip(s) {
            f(i, k, u as usize, v);
        }
    }
}

/// Fills the columns of the ranges `ks` (ranges of `len` columns; `out`
/// and `cursor` start at the first of them), splitting the ranges in
/// halves with `rayon::join`, which needs no heap allocation.
fn fill_columns<T: Copy + Send + Sync>(
    rows: &BlockRows<(u32, T)>,
    ptr: &[usize],
    len: usize,
    ks: std::ops::Range<usize>,
    out: &mut [(u32, u32, T)],
    cursor: &mut [usize],
) {
    let m = ptr.len() - 1;
    let first = |k: usize| (k * len).min(m);
    if ks.len() > 1 {
        let mid = ks.start + ks.len() / 2;
        let (o0, o1) = out.split_at_mut(ptr[first(mid)] - ptr[first(ks.start)]);
        let (c0, c1) = cursor.split_at_mut(first(mid) - first(ks.start));
        rayon::join(
            || fill_columns(rows, ptr, len, ks.start..mid, o0, c0),
            || fill_columns(rows, ptr, len, mid..ks.end, o1, c1),
        );
        return;
    }
    let (lo, hi) = (first(ks.start), first(ks.end));
    let base = ptr[lo];
    for_each_in_columns(rows, lo, hi, |i, k, u, v| {
        let at = &mut cursor[u - lo];
        out[*at - base] = (i as u32, k as u32, v);
        *at += 1;
    });
}

/// The exact projection: its options, its last assembly (with the rows and
/// columns of Ĝ, which the correction reuses) and its scratch.
#[derive(Debug, Clone)]
pub struct ExactProjection {
    /// The last assembly.
    pub assembly: Assembly,
    stabilisation: f64,
    density_excess: DensityExcess,
    stabilisation_operator: StabilisationOperator,
    gamma: f64,
    relaxation: f64,
    /// The wall particle of each dummy (or u32::MAX).
    owner: Vec<u32>,
    /// h_d = ρ g (y_wall − y_d) of each dummy with a wall, else 0.
    hydrostatic_offset: Vec<f64>,
    /// a_ij of every listed pair, at the neighbour list's places (zero
    /// for the pairs without weight): computed once, read three times.
    pair_weight: Vec<Vec2>,
    /// M_i⁻¹ of each particle (the identity but at fluid particles).
    minv: Vec<Matrix2<f64>>,
    /// Rows of Ĝ by particle, columns the unknowns.
    g_rows: BlockRows<(u32, Vec2)>,
    /// Columns of Ĝ by unknown, rows the fluid particles.
    g_cols: Columns,
    /// Ĥ_i, the known part of each gradient.
    known: Vec<Vec2>,
    /// d / n0, the factor from Ĝ to G.
    gradient_scale: f64,
    /// Rows of R by unknown (§4.5, the linear-residual stabilisation).
    r_rows: BlockRows<(u32, f64)>,
    /// Columns of R.
    r_cols: Columns<f64>,
    /// Upper triangles (columns ≥ the row) of the rows of A (ĜᵀĜ plus the stabilisation).
    rows: BlockRows<(u32, f64)>,
    /// Scratch: fill cursors of Ĝ's columns, then per row of ĜᵀĜ the
    /// entries of its lower triangle and their fill cursor.
    lower: Vec<usize>,
    /// Scratch: each particle's unknown (or u32::MAX) and its share of the
    /// right-hand side there.
    shares: Vec<(u32, f64)>,
}

/// Per-thread accumulator of the row being assembled: the running sum of
/// each column, whether the column is in the row yet, and the row's columns
/// in the order of their first contribution; reset after every row.
#[derive(Default)]
struct RowSums {
    sum: Vec<f64>,
    seen: Vec<bool>,
    cols: Vec<u32>,
}

thread_local! {
    static ROW_SUMS: std::cell::RefCell<RowSums> = std::cell::RefCell::new(RowSums::default());
}

/// a_ij = r_ij w_ij / |r_ij|² (number-density radius); zero outside r_e
/// and for coincident pairs, and only there (|r_ij| w / |r_ij|² cannot
/// underflow at any spacing a fluid has).
fn moment_weight(pos: &[Vec2], ops: &Operators, i: usize, j: usize) -> Vec2 {
    let rij = pos[j] - pos[i];
    let r2 = rij.norm_squared();
    let w = ops.kernel.weight_sq(r2, ops.lattice.re_n);
    if w > 0.0 && r2 > 0.0 {
        rij * (w / r2)
    } else {
        Vec2::zeros()
    }
}

/// The neighbours of `i` with their a_ij, the pairs without weight left out.
#[inline]
fn weighted<'a>(
    nb: &'a NeighbourList,
    pair_weight: &'a [Vec2],
    i: usize,
) -> impl Iterator<Item = (usize, Vec2)> + 'a {
    let (s, e) = (nb.offsets[i], nb.offsets[i + 1]);
    nb.indices[s..e]
        .iter()
        .zip(&pair_weight[s..e])
        .filter(|(_, a)| **a != Vec2::zeros())
        .map(|(&j, &a)| (j as usize, a))
}

/// The particle whose unknown p_j stands for (§4.3): itself, a dummy's
/// wall, or none (a dry wall particle, a dummy without a wet wall).
fn column(inp: &PpeInput<'_>, owner: &[u32], j: usize) -> Option<u32> {
    match inp.kind[j] {
        Kind::Fluid => Some(j as u32),
        // A wall particle short of number density (n* < β n0: above the
        // waterline or at it) is dry: p = 0 there, as in the approximate
        // projection. As a node, its D u = 0 would also stop the fluid
        // from sliding up along the wall.
        Kind::Wall => (!inp.surface[j]).then_some(j as u32),
        Kind::Dummy => (owner[j] != u32::MAX).then_some(owner[j]),
    }
}

/// Sorts `row` by column (stably) and folds entries of equal columns with
/// `add`, in their original order: the same bits at any thread count.
fn merge_sorted<T: Copy>(row: &mut Vec<(u32, T)>, add: impl Fn(&mut T, T)) {
    row.sort_by_key(|e| e.0);
    let mut w = 0;
    for r in 0..row.len() {
        if w > 0 && row[w - 1].0 == row[r].0 {
            let v = row[r].1;
            add(&mut row[w - 1].1, v);
        } else {
            row[w] = row[r];
            w += 1;
        }
    }
    row.truncate(w);
}

/// Row ranges of [`mirror_upper`], filled in parallel. Each range scans the
/// ends of the upper rows before it, about eight passes over n row ends in
/// all, next to nothing beside the copy of the entries.
const MIRROR_RANGES: usize = 16;

/// `f(u, l, v)` for every entry (u, l) of `upper` with u < l and l in
/// `lo..hi`, in ascending u (and ascending l within a row).
fn for_each_mirrored(
    upper: &BlockRows<(u32, f64)>,
    lo: usize,
    hi: usize,
    mut f: impl FnMut(usize, usize, f64),
) {
    for u in 0..hi.min(upper.len()) {
        let row = upper.row(u);
        if row.last().is_none_or(|e| (e.0 as usize) < lo) {
            continue;
        }
        let from = lo.max(u + 1);
        let s = row.partition_point(|e| (e.0 as usize) < from);
        for &(l, v) in &row[s..] {
            let l = l as usize;
            if l >= hi {
                break;
            }
            f(u, l, v);
        }
    }
}

/// The symmetric matrix whose rows from the diagonal on are `upper`
/// (columns ascending), written to `a`; `lower` is scratch. Row u is the
/// mirrored entries (l, u) of the rows l < u in ascending l, then `upper[u]`.
/// Rows are written by [`MIRROR_RANGES`] ranges in parallel; where an entry
/// goes depends on the pattern alone, so the bits do not depend on the
/// thread count.
fn mirror_upper(upper: &BlockRows<(u32, f64)>, lower: &mut Vec<usize>, a: &mut CsrMatrix) {
    let m = upper.len();
    let len = m.div_ceil(MIRROR_RANGES).max(1);
    // Entries of each row's lower triangle.
    lower.clear();
    lower.resize(m, 0);
    lower
        .par_chunks_mut(len)
        .enumerate()
        .for_each(|(k, count)| {
            let lo = k * len;
            for_each_mirrored(upper, lo, lo + count.len(), |_, l, _| count[l - lo] += 1);
        });
    a.row_ptr.clear();
    a.row_ptr.push(0);
    let mut nnz = 0;
    for (u, row) in upper.iter().enumerate() {
        nnz += lower[u] + row.len();
        a.row_ptr.push(nnz);
    }
    set_len_for_overwrite(&mut a.cols, nnz, 0);
    set_len_for_overwrite(&mut a.vals, nnz, 0.0);
    let ranges = m.div_ceil(len);
    mirror_ranges(
        upper,
        &a.row_ptr,
        len,
        0..ranges,
        (&mut a.cols[..], &mut a.vals[..]),
        &mut lower[..],
    );
}

/// Writes the rows of the ranges `ks` (ranges of `len` rows; `out` and
/// `count` start at the first of them), splitting the ranges in halves
/// with `rayon::join`, which needs no heap allocation.
fn mirror_ranges(
    upper: &BlockRows<(u32, f64)>,
    row_ptr: &[usize],
    len: usize,
    ks: std::ops::Range<usize>,
    out: (&mut [u32], &mut [f64]),
    count: &mut [usize],
) {
    let m = upper.len();
    let first = |k: usize| (k * len).min(m);
    if ks.len() > 1 {
        let mid = ks.start + ks.len() / 2;
        let at = row_ptr[first(mid)] - row_ptr[first(ks.start)];
        let (c0, c1) = out.0.split_at_mut(at);
        let (v0, v1) = out.1.split_at_mut(at);
        let (n0, n1) = count.split_at_mut(first(mid) - first(ks.start));
        rayon::join(
            || mirror_ranges(upper, row_ptr, len, ks.start..mid, (c0, v0), n0),
            || mirror_ranges(upper, row_ptr, len, mid..ks.end, (c1, v1), n1),
        );
        return;
    }
    let (lo, hi) = (first(ks.start), first(ks.end));
    let base = row_ptr[lo];
    let (cols, vals) = out;
    // Each row's upper triangle after its lower one; `count` becomes the
    // fill cursor of the lower one.
    for l in lo..hi {
        let at = row_ptr[l] - base + count[l - lo];
        for (k, &(c, v)) in upper.row(l).iter().enumerate() {
            cols[at + k] = c;
            vals[at + k] = v;
        }
        count[l - lo] = row_ptr[l] - base;
    }
    for_each_mirrored(upper, lo, hi, |u, l, v| {
        let at = &mut count[l - lo];
        cols[*at] = u as u32;
        vals[*at] = v;
        *at += 1;
    });
}

/// Method §4.4: a fluid particle whose number density is more than this
/// fraction of n0 below its reference is short of support (the two surface
/// rows, at 0.65 and 0.95 n0 on the lattice) and is left out of the
/// smoothed excess of its neighbours.
const SHORT_OF_SUPPORT: f64 = 0.03;

impl ExactProjection {
    /// The same projection with the density term's excess taken as
    /// `density_excess` (§4.4).
    pub fn with_density_excess(self, density_excess: DensityExcess) -> Self {
        Self {
            density_excess,
            ..self
        }
    }

    /// The projection with stabilisation ε (§4.5), the weight γ of the
    /// compression-only density term (§4.4) and that term's relaxation.
    pub fn new(stabilisation: f64, gamma: f64, relaxation: f64) -> Self {
        Self {
            assembly: Assembly::default(),
            stabilisation,
            density_excess: DensityExcess::Particle,
            stabilisation_operator: StabilisationOperator::Laplacian,
            gamma,
            relaxation,
            owner: Vec::new(),
            hydrostatic_offset: Vec::new(),
            pair_weight: Vec::new(),
            minv: Vec::new(),
            g_rows: BlockRows::default(),
            g_cols: Columns::default(),
            known: Vec::new(),
            gradient_scale: 0.0,
            r_rows: BlockRows::default(),
            r_cols: Columns::default(),
            rows: BlockRows::default(),
            lower: Vec::new(),
            shares: Vec::new(),
        }
    }

    /// The same projection with the stabilisation operator `op` (§4.5).
    pub fn with_stabilisation_operator(self, op: StabilisationOperator) -> Self {
        Self {
            stabilisation_operator: op,
            ..self
        }
    }

    /// Number of unknowns of the last assembly.
    pub fn unknowns(&self) -> usize {
        self.assembly.unknowns()
    }

    /// The wall particle whose pressure each dummy takes (nearest within
    /// the neighbour list's search radius, lowest index on a tie), and its
    /// hydrostatic offset h_d = ρ g (y_wall − y_d), so that a hydrostatic
    /// field is one the gradient of the fluid next to the walls sees whole
    /// (§4.3). Pairs in the skin beyond that radius are listed or not by
    /// when the list was built, so they must not decide (§2.1).
    fn dummy_owners(&mut self, inp: &PpeInput<'_>) {
        let (pos, nb, kind) = (inp.pos, inp.neighbours, inp.kind);
        let n = pos.len();
        let radius2 = nb.radius() * nb.radius();
        self.owner.clear();
        self.owner.resize(n, u32::MAX);
        self.owner.par_iter_mut().enumerate().for_each(|(d, o)| {
            if kind[d] != Kind::Dummy {
                return;
            }
            let mut best = radius2;
            for &j in nb.of(d) {
                let r2 = (pos[j as usize] - pos[d]).norm_squared();
                if kind[j as usize] == Kind::Wall && r2 < best {
                    best = r2;
                    *o = j;
                }
            }
            // A dry wall particle has p = 0, and so have its dummies.
            if *o != u32::MAX && inp.surface[*o as usize] {
                *o = u32::MAX;
            }
        });
        let owner = &self.owner;
        let (rho, g) = (inp.density, inp.gravity);
        self.hydrostatic_offset.clear();
        self.hydrostatic_offset.extend((0..n).map(|d| {
            if owner[d] == u32::MAX {
                0.0
            } else {
                rho * g * (pos[owner[d] as usize].y - pos[d].y)
            }
        }));
    }

    /// a_ij of every listed pair ([`moment_weight`]).
    fn pair_weights(&mut self, inp: &PpeInput<'_>) {
        let (pos, nb, ops) = (inp.pos, inp.neighbours, inp.ops);
        set_len_for_overwrite(&mut self.pair_weight, nb.indices.len(), Vec2::zeros());
        par_fill_rows(&nb.offsets, &mut self.pair_weight[..], |i, row| {
            for (a, &j) in row.iter_mut().zip(nb.of(i)) {
                *a = moment_weight(pos, ops, i, j as usize);
            }
        });
    }

    /// M_i⁻¹ of each fluid particle (identity elsewhere, or where M_i is
    /// nearly singular): the correction that makes D exact for linear
    /// velocity fields on a one-sided neighbourhood (§4.1).
    fn moment_inverses(&mut self, inp: &PpeInput<'_>) {
        let (pos, nb, kind, ops) = (inp.pos, inp.neighbours, inp.kind, inp.ops);
        let pair_weight = &self.pair_weight;
        self.minv.clear();
        self.minv.resize(pos.len(), Matrix2::identity());
        self.minv.par_iter_mut().enumerate().for_each(|(i, mi)| {
            if kind[i] != Kind::Fluid {
                return;
            }
            let mut m = Matrix2::<f64>::zeros();
            for (j, aij) in weighted(nb, pair_weight, i) {
                m += aij * (pos[j] - pos[i]).transpose();
            }
            if let Some(inv) = moment_correction(m * (DIM / ops.lattice.n0)) {
                *mi = inv;
            }
        });
    }

    /// Rows of Ĝ by particle column: (column, vector), merged; and the
    /// known part Ĥ_i = Σ_d h_d a_id of each gradient.
    fn gradient_rows(&mut self, inp: &PpeInput<'_>) {
        let (nb, kind) = (inp.neighbours, inp.kind);
        let n = inp.pos.len();
        let (owner, minv, hydro) = (&self.owner, &self.minv, &self.hydrostatic_offset);
        let pair_weight = &self.pair_weight;
        self.known.clear();
        self.known.resize(n, Vec2::zeros());
        self.g_rows.fill_with(&mut self.known, |i, row, h| {
            if kind[i] != Kind::Fluid {
                return;
            }
            let mut own = Vec2::zeros();
            for (j, aij) in weighted(nb, pair_weight, i) {
                own += aij;
                if let Some(c) = column(inp, owner, j) {
                    let gij = minv[j] * aij;
                    row.push((c, gij));
                    if kind[j] == Kind::Dummy {
                        *h += gij * hydro[j];
                    }
                }
            }
            if let Some(c) = column(inp, owner, i) {
                row.push((c, minv[i] * own));
            }
            merge_sorted(row, |x, y| *x += y);
            // A zero entry (own = 0 on a symmetric neighbourhood) is no
            // coupling; an isolated particle then has no column and keeps p = 0.
            row.retain(|e| e.1 != Vec2::zeros());
        });
    }

    /// Numbers the columns that some gradient uses, in particle order, and
    /// turns Ĝ's rows to unknown columns; the columns of Ĝ: for each
    /// unknown, the fluid rows that use it, in ascending row order.
    fn gradient_columns(&mut self, n: usize) {
        let asm = &mut self.assembly;
        asm.unknown_of.clear();
        asm.unknown_of.resize(n, u32::MAX);
        for row in self.g_rows.iter() {
            for &(c, _) in row {
                asm.unknown_of[c as usize] = 0;
            }
        }
        asm.particle_of.clear();
        for k in 0..n {
            if asm.unknown_of[k] == 0 {
                asm.unknown_of[k] = asm.particle_of.len() as u32;
                asm.particle_of.push(k as u32);
            }
        }
        let m = asm.particle_of.len();
        let unknown_of = &asm.unknown_of;
        self.g_rows
            .for_each_entry_mut(|e| e.0 = unknown_of[e.0 as usize]);
        self.g_cols.transpose_of(&self.g_rows, m, &mut self.lower);
    }

    /// Rows of R (§4.5, [`StabilisationOperator::LinearResidual`]), by
    /// unknown: (R p)_u = p_u − Σ_v φ_uv p_v, φ the weights of the
    /// weighted least-squares fit p ≈ a + b·(r − r_u) over the unknowns v
    /// within r_e,lap (weights w_lap), evaluated at r_u (φ_uv = w_uv
    /// [M⁻¹ (1, x_v)]_0). Where M is nearly singular (fewer than three
    /// neighbours in general position) the fit is the weighted mean.
    fn residual_rows(&mut self, inp: &PpeInput<'_>) {
        let (pos, nb, ops) = (inp.pos, inp.neighbours, inp.ops);
        let asm = &self.assembly;
        let (unknown_of, particle_of) = (&asm.unknown_of, &asm.particle_of);
        let m = particle_of.len();
        let re = ops.lattice.re_lap;
        self.r_rows.fill(m, |u, row| {
            let k = particle_of[u] as usize;
            // The neighbours that enter the fit: (unknown, offset / r_e, weight).
            let fitted = || {
                nb.of(k).iter().filter_map(move |&v| {
                    let v = v as usize;
                    let d = pos[v] - pos[k];
                    let w = ops.weight_lap_sq(d.norm_squared());
                    (v != k && unknown_of[v] != u32::MAX && w > 0.0)
                        .then(|| (unknown_of[v], d / re, w))
                })
            };
            let (mut moments, mut sum_w) = (Matrix3::<f64>::zeros(), 0.0);
            for (_, x, w) in fitted() {
                let e = Vector3::new(1.0, x.x, x.y);
                moments += e * e.transpose() * w;
                sum_w += w;
            }
            if sum_w == 0.0 {
                return;
            }
            // Offsets in units of r_e, so that a determinant this small
            // against Σw³ is a fit along a line at best: the mean then.
            let first_row = (moments.determinant() / sum_w.powi(3) > 1e-6)
                .then(|| moments.try_inverse())
                .flatten()
                .map(|inv| inv.row(0).transpose());
            row.push((u as u32, 1.0));
            for (c, x, w) in fitted() {
                let phi = match first_row {
                    Some(f) => w * (f[0] + f[1] * x.x + f[2] * x.y),
                    None => w / sum_w,
                };
                row.push((c, -phi));
            }
            merge_sorted(row, |a, b| *a += b);
        });
        self.r_cols.transpose_of(&self.r_rows, m, &mut self.lower);
    }

    /// A = ĜᵀĜ + ε K (§4.2, §4.5), K the graph Laplacian of the Laplacian
    /// weights among the unknowns, scaled as ĜᵀĜ for smooth fields; or
    /// ĜᵀĜ + ε s n0 RᵀR with the linear-residual stabilisation.
    ///
    /// Only the upper triangle (columns l ≥ u) is summed; the lower one is
    /// its mirror. Entry (u, l) sums g_iu·g_il over the rows i that use both
    /// in ascending i, and so does (l, u): the mirror has the bits a full
    /// assembly would give, at half its products.
    fn normal_matrix(&mut self, inp: &PpeInput<'_>) {
        let (pos, nb, ops) = (inp.pos, inp.neighbours, inp.ops);
        let (g_rows, g_cols) = (&self.g_rows, &self.g_cols);
        let asm = &mut self.assembly;
        let m = asm.particle_of.len();
        let stab = self.stabilisation * 2.0 * ops.lattice.n0 / (DIM * ops.lattice.lambda);
        // §4.5: ε s n0 RᵀR has about the diagonal of ε s K on the lattice.
        let (stab, residual) = match self.stabilisation_operator {
            StabilisationOperator::Laplacian => (stab, 0.0),
            StabilisationOperator::LinearResidual => (0.0, stab * ops.lattice.n0),
        };
        let (r_rows, r_cols) = (&self.r_rows, &self.r_cols);
        let (unknown_of, particle_of) = (&asm.unknown_of, &asm.particle_of);
        // Row u of ĜᵀĜ from column u on: Σ over the rows i using u of g_iu · g_il.
        self.rows.fill(m, |u, row| {
            ROW_SUMS.with(|sums| {
                let RowSums { sum, seen, cols } = &mut *sums.borrow_mut();
                if sum.len() < m {
                    sum.resize(m, 0.0);
                    seen.resize(m, false);
                }
                // Sum each column in visiting order from its first
                // contribution (the same bits at any thread count). A NaN
                // term stays in its sum, for the solve's finiteness check.
                let mut add = |l: u32, v: f64| {
                    let l = l as usize;
                    if seen[l] {
                        sum[l] += v;
                    } else {
                        seen[l] = true;
                        sum[l] = v;
                        cols.push(l as u32);
                    }
                };
                let u32_u = u as u32;
                // Ĝ's rows are sorted by column: row i's from column u on.
                for &(i, from, giu) in g_cols.col(u) {
                    for &(l, gil) in &g_rows.row(i as usize)[from as usize..] {
                        add(l, giu.dot(&gil));
                    }
                }
                if residual > 0.0 {
                    for &(w, from, rwu) in r_cols.col(u) {
                        for &(l, rwl) in &r_rows.row(w as usize)[from as usize..] {
                            add(l, residual * rwu * rwl);
                        }
                    }
                }
                if stab > 0.0 {
                    let k = particle_of[u] as usize;
                    let mut diag = 0.0;
                    for &v in nb.of(k) {
                        let v = v as usize;
                        if unknown_of[v] != u32::MAX {
                            let w = ops.weight_lap_sq((pos[v] - pos[k]).norm_squared());
                            if w > 0.0 {
                                if unknown_of[v] > u32_u {
                                    add(unknown_of[v], -stab * w);
                                }
                                diag += stab * w;
                            }
                        }
                    }
                    add(u32_u, diag);
                }
                cols.sort_unstable();
                row.extend(cols.iter().map(|&l| (l, sum[l as usize])));
                for &l in cols.iter() {
                    seen[l as usize] = false;
                }
                cols.clear();
            });
        });
        mirror_upper(&self.rows, &mut self.lower, &mut asm.system.matrix);
        asm.system.diagonal_from_matrix();
    }

    /// b_u = (ρ/Δt)(n0/d)² target_u − (ĜᵀĤ)_u, the target −D u* plus the
    /// compression-only density term at the fluid particles (§4.4).
    fn source_term(&mut self, inp: &PpeInput<'_>) {
        let (nb, kind, ops) = (inp.neighbours, inp.kind, inp.ops);
        let lat = ops.lattice;
        let (rho, dt) = (inp.density, inp.dt);
        let c = DIM / lat.n0;
        self.gradient_scale = c;
        let (g_cols, known, minv) = (&self.g_cols, &self.known, &self.minv);
        let asm = &mut self.assembly;
        let m = asm.particle_of.len();
        let rhs = &mut asm.system.rhs;
        rhs.resize(m, 0.0);
        rhs.par_iter_mut().enumerate().for_each(|(u, b)| {
            *b = -g_cols
                .col(u)
                .iter()
                .map(|&(i, _, giu)| giu.dot(&known[i as usize]))
                .sum::<f64>();
        });
        // −D u* of each particle, added to its column's unknown.
        let relaxation = self.relaxation;
        let reference = |k: usize| {
            inp.reference_number_density
                .get(k)
                .copied()
                .unwrap_or(lat.n0)
        };
        let excess = |j: usize| inp.start_number_density[j] - reference(j);
        // §4.4: the mean excess of k and of its fluid neighbours that are
        // not short of support (the surface rows are), weighted by the
        // quartic spline of radius r_e,n whatever the kernel (the 1/r one
        // has no finite weight at r = 0).
        let smooth = |r: f64| Kernel::QuarticSpline.weight(r, lat.re_n);
        let smoothed_excess = |k: usize| {
            let (mut sum, mut weights) = (excess(k), smooth(0.0));
            for &j in nb.of(k) {
                let j = j as usize;
                if j != k && kind[j] == Kind::Fluid && excess(j) > -SHORT_OF_SUPPORT * lat.n0 {
                    let w = smooth((inp.pos[j] - inp.pos[k]).norm());
                    sum += w * excess(j);
                    weights += w;
                }
            }
            sum / weights
        };
        let compression = |n: f64, k: usize| relaxation * (n - reference(k)) / (lat.n0 * dt);
        let (owner, unknown_of, pair_weight) = (&self.owner, &asm.unknown_of, &self.pair_weight);
        let (gamma, density_excess) = (self.gamma, self.density_excess);
        // Each particle's share in parallel, then added to its unknown in
        // particle order (the same bits at any thread count).
        set_len_for_overwrite(&mut self.shares, kind.len(), (u32::MAX, 0.0));
        self.shares
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, share)| {
                *share = (u32::MAX, 0.0);
                let Some(col) = column(inp, owner, k) else {
                    return;
                };
                let u = unknown_of[col as usize];
                if u == u32::MAX {
                    return;
                }
                let mut target = 0.0;
                for (j, akj) in weighted(nb, pair_weight, k) {
                    target -= (inp.vel[j] - inp.vel[k]).dot(&(minv[k] * akj));
                }
                target *= c;
                // The density term at fluid particles only: a wall particle's
                // number density is short wherever the fluid is, by design.
                if col as usize == k && kind[k] == Kind::Fluid {
                    let n = match density_excess {
                        DensityExcess::Particle => inp.start_number_density[k],
                        DensityExcess::Smoothed => reference(k) + smoothed_excess(k),
                    };
                    target += gamma * compression(n, k).max(0.0);
                }
                *share = (u, (rho / dt) * target / (c * c));
            });
        for &(u, share) in &self.shares {
            if u != u32::MAX {
                rhs[u as usize] += share;
            }
        }
    }

    /// G p at every fluid particle after a solve: the operator of that
    /// solve, (d/n0)(Ĝ p + Ĥ), written to `out` (zero for other particles).
    pub fn gradient(&self, out: &mut [Vec2]) {
        let c = self.gradient_scale;
        let (x, rows, known) = (&self.assembly.system.x, &self.g_rows, &self.known);
        out.par_iter_mut().enumerate().for_each(|(i, g)| {
            *g = match (i < rows.len()).then(|| rows.row(i)) {
                Some(row) if !row.is_empty() || known[i] != Vec2::zeros() => {
                    (row.iter()
                        .map(|&(u, giu)| giu * x[u as usize])
                        .sum::<Vec2>()
                        + known[i])
                        * c
                }
                _ => Vec2::zeros(),
            };
        });
    }

    /// D̃ u = −Gᵀ u at every unknown of the last assembly (a wall's includes
    /// its dummies'), for velocities `vel` of the fluid particles: the
    /// divergence this projection drives to zero.
    pub fn divergence(&self, vel: &[Vec2], out: &mut Vec<f64>) {
        let c = self.gradient_scale;
        out.clear();
        out.extend(self.g_cols.iter().map(|col| {
            -c * col
                .iter()
                .map(|&(i, _, giu)| giu.dot(&vel[i as usize]))
                .sum::<f64>()
        }));
    }
}

impl PressureProjection for ExactProjection {
    /// Assembles A = ĜᵀĜ + ε K and b (§4.2–4.5).
    fn assemble(&mut self, inp: &PpeInput<'_>) {
        self.dummy_owners(inp);
        self.pair_weights(inp);
        self.moment_inverses(inp);
        self.gradient_rows(inp);
        self.gradient_columns(inp.pos.len());
        if self.stabilisation_operator == StabilisationOperator::LinearResidual {
            self.residual_rows(inp);
        }
        self.normal_matrix(inp);
        self.source_term(inp);
        // No pinning: a group with a free surface or a wall has no null space
        // to remove, since a constant pressure then moves the particles whose
        // neighbourhood is one-sided. (A sealed, perfectly regular box would
        // leave GᵀG singular; CG then stops with an error.)
        self.assembly.pinning.clear();
    }

    fn assembly(&self) -> &Assembly {
        &self.assembly
    }

    fn assembly_mut(&mut self) -> &mut Assembly {
        &mut self.assembly
    }

    /// Gives every dummy particle the pressure of its wall particle plus
    /// ρ g Δy (§4.3).
    fn extend_to_dummies(&self, pressure: &mut [f64]) {
        for (d, &o) in self.owner.iter().enumerate() {
            if o != u32::MAX {
                pressure[d] = pressure[o as usize] + self.hydrostatic_offset[d];
            }
        }
    }

    /// The G of the solve itself ([`ExactProjection::gradient`]).
    fn velocity_correction(
        &self,
        _particles: &Particles,
        _neighbours: &NeighbourList,
        _ops: &Operators,
        scale: f64,
        out: &mut [Vec2],
    ) {
        self.gradient(out);
        out.par_iter_mut().for_each(|g| *g *= scale);
    }
}

#[cfg(test)]
mod tests {
    use super::{mirror_upper, BlockRows, Columns, COLUMN_RANGES, MIRROR_RANGES};
    use crate::linsolve::CsrMatrix;

    /// A symmetric pattern with couplings near the diagonal and some far
    /// off it, over more rows than there are ranges: the mirror gives each
    /// row all its entries in ascending columns, as the dense matrix has them.
    #[test]
    fn the_mirror_of_an_upper_triangle_is_the_whole_symmetric_matrix() {
        let m = 7 * MIRROR_RANGES + 5;
        let value = |u: usize, l: usize| {
            let (a, b) = (u.min(l), u.max(l));
            let near = b - a <= 3 && (a + 2 * b) % 4 != 1;
            let far = (a * 7 + b * 3) % 29 == 0;
            (a == b || near || far).then_some(1.0 + a as f64 + 0.001 * b as f64)
        };
        let mut upper = BlockRows::<(u32, f64)>::default();
        upper.fill(m, |u, row| {
            row.extend((u..m).filter_map(|l| value(u, l).map(|v| (l as u32, v))));
        });
        let (mut lower, mut a) = (Vec::new(), CsrMatrix::default());
        for _ in 0..2 {
            mirror_upper(&upper, &mut lower, &mut a);
            assert_eq!(a.n(), m);
            for u in 0..m {
                let want: Vec<(usize, f64)> =
                    (0..m).filter_map(|l| value(u, l).map(|v| (l, v))).collect();
                let got: Vec<(usize, f64)> = a.entries(u).collect();
                assert_eq!(got, want, "row {u}");
            }
        }
    }

    /// Rows with ascending columns, some empty, over more columns than there
    /// are ranges: the columns list, for each column, every (row, place,
    /// value) that uses it in ascending rows, on one thread and on three.
    #[test]
    fn the_columns_of_sorted_rows_are_their_transpose_at_any_thread_count() {
        let (n, m) = (5 * COLUMN_RANGES + 3, 9 * COLUMN_RANGES + 2);
        let used = |i: usize, u: usize| (i * 3 + u * 5) % 7 < 2 || u == (i * 13) % m;
        let mut rows = BlockRows::<(u32, f64)>::default();
        rows.fill(n, |i, row| {
            if i % 11 != 4 {
                row.extend(
                    (0..m)
                        .filter(|&u| used(i, u))
                        .map(|u| (u as u32, (i * m + u) as f64)),
                );
            }
        });
        let want: Vec<Vec<(u32, u32, f64)>> = (0..m)
            .map(|u| {
                (0..n)
                    .filter_map(|i| {
                        let k = rows.row(i).iter().position(|e| e.0 as usize == u)?;
                        Some((i as u32, k as u32, rows.row(i)[k].1))
                    })
                    .collect()
            })
            .collect();
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (mut cols, mut cursor) = (Columns::<f64>::default(), Vec::new());
            pool.install(|| cols.transpose_of(&rows, m, &mut cursor));
            let got: Vec<Vec<(u32, u32, f64)>> = cols.iter().map(|c| c.to_vec()).collect();
            assert_eq!(got, want, "{threads} threads");
        }
    }
}
