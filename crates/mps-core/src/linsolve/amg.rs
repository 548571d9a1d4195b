//! Smoothed-aggregation algebraic multigrid (SA-AMG) as the preconditioner
//! of the conjugate gradient (`docs/method.md` §5).
//!
//! Method (Vaněk, Mandel & Brezina 1996, Computing 56; the variant of
//! pyamg's `smoothed_aggregation_solver`):
//!
//! 1. strength of connection: j is strong for i when
//!    |a_ij| ≥ θ sqrt(a_ii a_jj);
//! 2. greedy aggregation in index order (three passes: root plus its free
//!    strong neighbours; leftovers join the strongest neighbouring
//!    aggregate; what is left forms new aggregates), so the hierarchy is the
//!    same at any thread count;
//! 3. tentative prolongator P̂ piecewise constant on the aggregates, smoothed
//!    once by damped Jacobi on the strength-filtered matrix A_f (weak
//!    couplings lumped into the diagonal, so row sums are kept):
//!    P = (I − ω D_f⁻¹ A_f) P̂, ω = 4/3 / ρ(D_f⁻¹ A_f);
//! 4. Galerkin coarse operator A_c = Pᵀ A P, levels until at most
//!    [`MAX_COARSE`] unknowns, the coarsest solved by dense Cholesky;
//! 5. one V(1,1) cycle with damped Jacobi (ω_s = 4/3 / ρ(D⁻¹A)) before and
//!    after the coarse correction. Pre- and post-smoother are the same
//!    symmetric operator, so the cycle is a symmetric positive-definite
//!    preconditioner and CG stays valid.
//!
//! ρ is estimated by a few power iterations from a fixed start vector.
//!
//! Why in-house: no crate fitted. faer has no multigrid; scirs2-sparse's
//! SA-AMG brings ndarray and
//! its own CSR type and allocates its hierarchy on every setup, while the
//! PPE matrix changes every step (particles move), so the setup runs on every
//! solve and must reuse its buffers (no heap allocation in a steady step) and
//! give the same bits at any thread count. Every buffer here lives in
//! [`Hierarchy`] and is reused; parallel loops are per row (each row summed
//! in a fixed order) and the only reductions are max (exact).

use super::cholesky::DenseCholesky;
use super::{copy_into, room, set_len, set_len_for_overwrite, CsrMatrix, SolveError};
use crate::neighbours::{par_fill_rows, BLOCK};
use rayon::prelude::*;

/// Strength threshold θ. With r_e = 3.1 l0 a lattice row's off-diagonal
/// entries are 1–12 % of its diagonal; θ = 0.04 keeps the nearest and
/// diagonal neighbours, so aggregates are about 3 × 3 particles.
const THETA: f64 = 0.04;
/// Coarsening stops at this many unknowns; that level is solved exactly.
pub const MAX_COARSE: usize = 128;
/// A coarsest level that stopped coarsening above this size is smoothed, not factored.
const MAX_DENSE: usize = 2000;
/// Levels at most.
const MAX_LEVELS: usize = 20;
/// Row stripes of the sparse products, each with its own accumulator. A
/// fixed number, so results do not depend on the thread count (each row
/// is computed by one sequential loop anyway).
const STRIPES: usize = 8;
/// Power iterations of the spectral-radius estimates.
const POWER_ITERATIONS: usize = 6;
/// The spectral-radius estimates of each level are redone every this many
/// setups and reused in between: they depend on the local shape of the
/// stencil, which changes little from one step to the next, and they cost
/// about as much as the rest of the setup (reports/performance.md).
const RHO_REFRESH: usize = 16;

/// One level: its operator (level 0 borrows the PPE matrix), the transfer
/// to the next level, and the cycle's vectors.
#[derive(Debug, Clone, Default)]
struct Level {
    /// A_k (empty at level 0).
    a: CsrMatrix,
    /// Diagonal of A_k.
    diag: Vec<f64>,
    /// ω_s / a_ii, the damped-Jacobi smoother.
    smooth: Vec<f64>,
    /// Prolongator to this level from the next, n_k × n_{k+1}.
    p: CsrMatrix,
    /// Restriction Pᵀ, n_{k+1} × n_k.
    r: CsrMatrix,
    /// A_k P (scratch of the Galerkin product).
    ap: CsrMatrix,
    /// ρ(D⁻¹A) and ρ(D_f⁻¹A_f) of the last estimate (0: none yet).
    rho: (f64, f64),
    /// Correction, right-hand side and residual of the cycle.
    x: Vec<f64>,
    b: Vec<f64>,
    t: Vec<f64>,
}

#[derive(Debug, Clone, Default)]
struct Stripe {
    acc: Vec<f64>,
    mark: Vec<u32>,
    touched: Vec<u32>,
    out: Vec<(u32, f64)>,
}

/// How the coarsest level is solved.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum Coarsest {
    #[default]
    Dense,
    /// Too large to factor and could not be coarsened further.
    Smooth,
}

/// The multigrid hierarchy and all its buffers, kept between solves.
#[derive(Debug, Clone, Default)]
pub struct Hierarchy {
    levels: Vec<Level>,
    used: usize,
    coarsest: Coarsest,
    dense: DenseCholesky,
    agg: Vec<u32>,
    buf: Vec<(u32, f64)>,
    counts: Vec<usize>,
    cursor: Vec<usize>,
    stripes: Vec<Stripe>,
    /// Setups done (for the refresh of the ρ estimates).
    setups: usize,
    /// The state of a hierarchy reused across solves ([`Hierarchy::setup_reused`]).
    frozen: Frozen,
}

/// A hierarchy kept for several solves (method §5): its coarse levels stay
/// as built. While the unknowns stay the build's, so does its finest level;
/// after they change, the finest level takes each solve's own matrix, with
/// the rows of the prolongator that was built carried over by unknown.
#[derive(Debug, Clone, Default)]
struct Frozen {
    /// Whether the hierarchy is kept this way.
    active: bool,
    /// Whether every solve since the build had the build's unknowns, each
    /// continuing itself: the cycle then runs on the build's matrix `a`
    /// whole, finest level included, and nothing is formed again.
    same_unknowns: bool,
    /// The finest matrix of the build.
    a: CsrMatrix,
    /// Whether the levels are still to be built from `a`: the hierarchy was
    /// restored from a [`MultigridCache`].
    restored: bool,
    /// The finest level's prolongator as built (rows: the unknowns of that solve).
    p: CsrMatrix,
    /// Solves since the build.
    age: usize,
    /// For each current unknown, the unknown of the build that it continues, or `u32::MAX`.
    of_current: Vec<u32>,
    /// Scratch: the next map, and a mark per unknown of the build.
    next: Vec<u32>,
    seen: Vec<bool>,
}

/// A reused hierarchy is rebuilt when fewer than this fraction of the
/// current unknowns continue one of the unknowns it was built for.
const MIN_KEPT: f64 = 0.9;

/// What a multigrid setup carries over from the earlier ones: the
/// spectral-radius estimates of every level allocated so far (ρ(D⁻¹A),
/// ρ(D_f⁻¹A_f); 0 where none was made yet), the count of setups, which
/// decides when they are refreshed (every 16 setups), and a hierarchy kept
/// across solves. A hierarchy restored from it sets up and cycles exactly
/// as the original.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MultigridCache {
    /// (ρ(D⁻¹A), ρ(D_f⁻¹A_f)) of each level, finest first.
    pub spectral_radii: Vec<(f64, f64)>,
    /// Setups done.
    pub setups: usize,
    /// The hierarchy kept for the coming solves (`multigrid_reuse` above 1;
    /// None when the next solve builds its own).
    pub kept: Option<KeptHierarchy>,
}

/// A hierarchy kept across solves, as the inputs of its build and how far
/// it has been followed since: its levels are built again from them
/// exactly (the build is deterministic and its ρ estimates are in the
/// cache), so storing the levels themselves is not needed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KeptHierarchy {
    /// The matrix it was built from (and with its diagonal).
    pub matrix: CsrMatrix,
    /// Solves since the build.
    pub age: usize,
    /// Whether every solve since the build had the build's unknowns, each
    /// continuing itself.
    pub same_unknowns: bool,
    /// For each unknown of the last solve, the unknown of the build that it
    /// continues, or `u32::MAX`.
    pub of_current: Vec<u32>,
}

impl KeptHierarchy {
    /// What is inconsistent in a kept hierarchy read from a file, if
    /// anything: a square matrix in compressed-row form and an unknown of
    /// the build (or none) for each current one.
    pub fn inconsistency(&self) -> Option<String> {
        let n = self.matrix.n();
        if let Some(e) = self.matrix.structure_error(n) {
            return Some(format!("kept multigrid matrix: {e}"));
        }
        self.of_current
            .iter()
            .find(|&&k| k != u32::MAX && k as usize >= n)
            .map(|k| format!("kept multigrid unknown {k} of a build with {n}"))
    }
}

impl Hierarchy {
    /// Number of levels of the last setup and, for each, (unknowns, nonzeros).
    pub fn shape(&self, a0: &CsrMatrix) -> Vec<(usize, usize)> {
        (0..self.used)
            .map(|k| {
                let a = if k == 0 { a0 } else { &self.levels[k].a };
                (a.n(), a.nnz())
            })
            .collect()
    }

    /// The data later setups reuse ([`MultigridCache`]).
    pub fn cache(&self) -> MultigridCache {
        let f = &self.frozen;
        MultigridCache {
            spectral_radii: self.levels.iter().map(|l| l.rho).collect(),
            setups: self.setups,
            kept: f.active.then(|| KeptHierarchy {
                matrix: f.a.clone(),
                age: f.age,
                same_unknowns: f.same_unknowns,
                of_current: f.of_current.clone(),
            }),
        }
    }

    /// Takes `cache` as if the setups it counts had been done here. The
    /// levels' matrices are built again by the next setup: a kept
    /// hierarchy's from the matrix it was built from, before that setup
    /// decides whether to keep it.
    pub fn restore_cache(&mut self, cache: &MultigridCache) {
        self.levels.clear();
        self.levels
            .extend(cache.spectral_radii.iter().map(|&rho| Level {
                rho,
                ..Level::default()
            }));
        self.setups = cache.setups;
        let f = &mut self.frozen;
        f.active = false;
        if let Some(kept) = &cache.kept {
            f.a.copy_from(&kept.matrix);
            copy_into(&mut f.of_current, &kept.of_current);
            f.age = kept.age;
            f.same_unknowns = kept.same_unknowns;
            f.active = true;
            f.restored = true;
        }
    }

    /// Builds the levels of a restored hierarchy from its build's matrix and
    /// that matrix's diagonal, as that build did: the setup counter is taken
    /// back to the build's, and the ρ estimates it leaves in the cache are
    /// those the build used or made (docs/method.md §8.4).
    fn rebuild_restored(&mut self) -> Result<(), SolveError> {
        self.frozen.restored = false;
        self.setups = self.setups.saturating_sub(1);
        let a = std::mem::take(&mut self.frozen.a);
        let diag: Vec<f64> = (0..a.n()).map(|i| a.diagonal(i)).collect();
        let built = self.build(&a, &diag);
        self.frozen.a = a;
        built?;
        self.frozen.p.copy_from(&self.levels[0].p);
        Ok(())
    }

    /// Builds the hierarchy for `a0` every `reuse` solves and reuses it for
    /// the solves in between (method §5). `previous` gives, for each unknown
    /// of `a0`, the unknown of the last solve that it continues (`u32::MAX`
    /// for a new one); without it, or when fewer than [`MIN_KEPT`] of the
    /// unknowns are continued, the hierarchy is rebuilt. With `reuse` = 1 this
    /// is [`Hierarchy::setup`]. `diag0` is a0's diagonal: a hierarchy
    /// restored from a [`MultigridCache`] takes it from its build's matrix.
    ///
    /// A reused hierarchy keeps its aggregates, its coarse operators and its
    /// ρ estimates. While every solve since the build has had the build's
    /// unknowns, each continuing itself, nothing is formed again and the
    /// cycle runs on the build's matrix. After that its finest level is
    /// `a0` itself, smoothed with a0's own diagonal; the prolongator's rows
    /// follow the unknowns (a new unknown has none, so only the smoother acts
    /// on it), and the restriction and A P are formed again from them. The
    /// cycle is then still symmetric and positive definite (a V(1,1) cycle is
    /// for any SPD coarse operator), so CG stays valid; only its iteration
    /// count depends on how far the matrix has moved since the build.
    pub fn setup_reused(
        &mut self,
        a0: &CsrMatrix,
        diag0: &[f64],
        reuse: usize,
        previous: Option<&[u32]>,
    ) -> Result<(), SolveError> {
        if self.frozen.restored {
            self.rebuild_restored()?;
        }
        let f = &mut self.frozen;
        if reuse > 1 && f.active && f.age + 1 < reuse {
            if let Some(prev) = previous.filter(|p| p.len() == a0.n()) {
                let itself = |(u, &q): (usize, &u32)| q as usize == u;
                if f.same_unknowns && prev.len() == f.a.n() && prev.iter().enumerate().all(itself) {
                    f.age += 1;
                    return Ok(());
                }
                if f.follow(prev) {
                    f.same_unknowns = false;
                    f.age += 1;
                    self.refresh_finest(a0, diag0);
                    return Ok(());
                }
            }
        }
        self.setup(a0, diag0)?;
        if reuse > 1 && self.used > 1 {
            let f = &mut self.frozen;
            f.p.copy_from(&self.levels[0].p);
            f.a.copy_from(a0);
            f.same_unknowns = true;
            let n = a0.n() as u32;
            f.of_current.clear();
            room(&mut f.of_current, n as usize);
            f.of_current.extend(0..n);
            f.age = 0;
            f.active = true;
        }
        Ok(())
    }

    /// The finest level of a reused hierarchy for `a0`: its diagonal and
    /// smoother, the prolongator's rows by [`Frozen::of_current`], the
    /// restriction and A P (which the post-smoothing residual needs; taking
    /// that residual from A instead, one more pass over A per cycle, cost as
    /// many instructions as the product saved).
    fn refresh_finest(&mut self, a0: &CsrMatrix, diag0: &[f64]) {
        let nc = self.levels[1].a.n();
        let n = a0.n();
        let lv = &mut self.levels[0];
        copy_into(&mut lv.diag, diag0);
        for v in [&mut lv.x, &mut lv.b, &mut lv.t] {
            set_len(v, n, 0.0);
        }
        let w = 4.0 / 3.0 / lv.rho.0;
        set_len(&mut lv.smooth, n, 0.0);
        lv.smooth
            .par_iter_mut()
            .zip(lv.diag.par_iter())
            .for_each(|(s, d)| *s = w / d);
        let (built, map) = (&self.frozen.p, &self.frozen.of_current);
        let row_len = |u: usize| match map[u] {
            u32::MAX => 0,
            k => built.row_ptr[k as usize + 1] - built.row_ptr[k as usize],
        };
        let p = &mut lv.p;
        p.row_ptr.clear();
        room(&mut p.row_ptr, n + 1);
        p.row_ptr.push(0);
        for u in 0..n {
            let last = p.row_ptr[u];
            p.row_ptr.push(last + row_len(u));
        }
        set_len_for_overwrite(&mut p.cols, p.row_ptr[n], 0);
        set_len_for_overwrite(&mut p.vals, p.row_ptr[n], 0.0);
        par_fill_rows(
            &p.row_ptr,
            (&mut p.cols[..], &mut p.vals[..]),
            |u, (cols, vals)| {
                if map[u] != u32::MAX {
                    let k = map[u] as usize;
                    let (from, to) = (built.row_ptr[k], built.row_ptr[k + 1]);
                    cols.copy_from_slice(&built.cols[from..to]);
                    vals.copy_from_slice(&built.vals[from..to]);
                }
            },
        );
        transpose(&lv.p, nc, &mut lv.r, &mut self.cursor);
        spgemm(a0, &lv.p, nc, &mut lv.ap, &mut self.stripes);
    }

    /// Builds the hierarchy for `a0` (symmetric positive definite, diagonal `diag0`).
    pub fn setup(&mut self, a0: &CsrMatrix, diag0: &[f64]) -> Result<(), SolveError> {
        self.frozen.active = false;
        self.frozen.restored = false;
        self.build(a0, diag0)
    }

    /// The levels for `a0`; the kept hierarchy's state is left as it is.
    fn build(&mut self, a0: &CsrMatrix, diag0: &[f64]) -> Result<(), SolveError> {
        if self.stripes.len() != STRIPES {
            self.stripes.resize_with(STRIPES, Stripe::default);
        }
        if self.levels.is_empty() {
            self.levels.reserve_exact(MAX_LEVELS + 1);
            self.levels.push(Level::default());
        }
        copy_into(&mut self.levels[0].diag, diag0);
        let refresh = self.setups.is_multiple_of(RHO_REFRESH);
        self.setups += 1;
        let mut k = 0;
        loop {
            if self.levels.len() < k + 2 {
                self.levels.push(Level::default());
            }
            let (lo, hi) = self.levels.split_at_mut(k + 1);
            let Level {
                a,
                diag,
                smooth,
                p,
                r,
                ap,
                rho: rho_cache,
                x,
                b,
                t,
            } = &mut lo[k];
            let a: &CsrMatrix = if k == 0 { a0 } else { a };
            let n = a.n();
            for v in [&mut *x, &mut *b, &mut *t] {
                set_len(v, n, 0.0);
            }
            // Smoother weight ω_s = 4/3 / ρ(D⁻¹A).
            if refresh || rho_cache.0 == 0.0 {
                rho_cache.0 = spectral_radius(a, x, t, |_, _, _| true);
            }
            let w = 4.0 / 3.0 / rho_cache.0;
            set_len(smooth, n, 0.0);
            smooth
                .par_iter_mut()
                .zip(diag.par_iter())
                .for_each(|(s, d)| *s = w / d);

            let last = n <= MAX_COARSE || k + 1 == MAX_LEVELS;
            let nc = if last {
                n
            } else {
                aggregate(a, diag, &mut self.agg)
            };
            if last || nc >= n || nc == 0 {
                self.used = k + 1;
                self.coarsest = if n <= MAX_DENSE {
                    self.dense.factor(a)?;
                    Coarsest::Dense
                } else {
                    Coarsest::Smooth
                };
                return Ok(());
            }
            // Smoothed prolongator on the filtered matrix.
            let strong = |i: usize, c: usize, v: f64| {
                c != i && v != 0.0 && v * v >= THETA * THETA * diag[i] * diag[c]
            };
            if refresh || rho_cache.1 == 0.0 {
                rho_cache.1 = spectral_radius(a, x, t, strong);
            }
            let rho_f = rho_cache.1;
            smoothed_prolongator(
                a,
                diag,
                &self.agg,
                4.0 / 3.0 / rho_f,
                p,
                &mut self.buf,
                &mut self.counts,
            );
            transpose(p, nc, r, &mut self.cursor);
            // Galerkin A_c = Pᵀ (A P).
            spgemm(a, p, nc, ap, &mut self.stripes);
            let next = &mut hi[0];
            spgemm(r, ap, nc, &mut next.a, &mut self.stripes);
            let ac = &next.a;
            set_len(&mut next.diag, nc, 0.0);
            next.diag.par_iter_mut().enumerate().for_each(|(i, d)| {
                *d = ac.diagonal(i);
            });
            if let Some(i) = next.diag.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
                return Err(SolveError::Breakdown(format!(
                    "multigrid: coarse level {} row {i} has diagonal {:e}",
                    k + 1,
                    next.diag[i]
                )));
            }
            k += 1;
        }
    }

    /// z = M⁻¹ r: one V(1,1) cycle from zero.
    ///
    /// Per level: x = S b and t = b − A S b in one pass (S the damped
    /// Jacobi), restrict t; after the coarse correction e, x += P e and the
    /// post-smoothing residual b − A x = t − (A P) e uses the stored A P (a
    /// third as many entries as A on the finest level), then x += S t.
    ///
    /// While a reused hierarchy has seen only its build's unknowns, the cycle
    /// runs on the build's matrix, finest level included (method §5).
    pub fn apply(&mut self, a0: &CsrMatrix, r: &[f64], z: &mut [f64]) {
        let f = &self.frozen;
        if f.active && f.same_unknowns && f.age > 0 {
            // Taken out and put back: the buffers move, nothing is allocated.
            let built = std::mem::take(&mut self.frozen.a);
            self.cycle(&built, r, z);
            self.frozen.a = built;
        } else {
            self.cycle(a0, r, z);
        }
    }

    /// One V(1,1) cycle with `a0` as the finest level's matrix.
    fn cycle(&mut self, a0: &CsrMatrix, r: &[f64], z: &mut [f64]) {
        let nl = self.used;
        self.levels[0].b.copy_from_slice(r);
        // Down: pre-smooth from zero, restrict the residual.
        for k in 0..nl - 1 {
            let (lo, hi) = self.levels.split_at_mut(k + 1);
            let lv = &mut lo[k];
            let a = if k == 0 { a0 } else { &lv.a };
            let (b, s) = (&lv.b, &lv.smooth);
            // x = S b, then t = b − A x.
            lv.x.par_iter_mut()
                .zip(b.par_iter().zip(s.par_iter()))
                .for_each(|(x, (b, s))| *x = s * b);
            residual(a, b, &lv.x, &mut lv.t);
            lv.r.mul_vec(&lv.t, &mut hi[0].b);
        }
        // Coarsest.
        {
            let lv = &mut self.levels[nl - 1];
            match self.coarsest {
                Coarsest::Dense => {
                    lv.x.copy_from_slice(&lv.b);
                    self.dense.solve(&mut lv.x);
                }
                Coarsest::Smooth => {
                    let a = if nl == 1 { a0 } else { &lv.a };
                    jacobi_sweeps(a, &lv.b, &lv.smooth, &mut lv.x, &mut lv.t, 4);
                }
            }
        }
        // Up: prolongate the correction, post-smooth.
        for k in (0..nl - 1).rev() {
            let (lo, hi) = self.levels.split_at_mut(k + 1);
            let lv = &mut lo[k];
            let (p, ap, s, xc) = (&lv.p, &lv.ap, &lv.smooth, &hi[0].x);
            lv.x.par_chunks_mut(BLOCK)
                .zip(lv.t.par_chunks_mut(BLOCK))
                .enumerate()
                .for_each(|(bk, (xs, ts))| {
                    let o = bk * BLOCK;
                    let (mut apx, mut px) = ([0.0; BLOCK], [0.0; BLOCK]);
                    ap.rows_dot(o, xc, &mut apx[..xs.len()]);
                    p.rows_dot(o, xc, &mut px[..xs.len()]);
                    for (k, (xi, ti)) in xs.iter_mut().zip(ts.iter_mut()).enumerate() {
                        let t = *ti - apx[k];
                        *xi += px[k] + s[o + k] * t;
                        *ti = t;
                    }
                });
        }
        z.copy_from_slice(&self.levels[0].x);
    }
}

impl Frozen {
    /// Maps the current unknowns onto the build's through `previous` (each
    /// current unknown's unknown in the last solve); false if too few are
    /// continued or the map is not one to one, and the hierarchy must be
    /// rebuilt.
    fn follow(&mut self, previous: &[u32]) -> bool {
        let old = &self.of_current;
        self.next.clear();
        room(&mut self.next, previous.len());
        self.next
            .extend(previous.iter().map(|&q| match old.get(q as usize) {
                Some(&k) => k,
                None => u32::MAX,
            }));
        let kept = self.next.iter().filter(|&&k| k != u32::MAX).count();
        if (kept as f64) < MIN_KEPT * previous.len() as f64 {
            return false;
        }
        set_len(&mut self.seen, self.p.n(), false);
        for &k in &self.next {
            if k == u32::MAX {
                continue;
            }
            match self.seen.get_mut(k as usize) {
                Some(s) if !*s => *s = true,
                _ => return false,
            }
        }
        std::mem::swap(&mut self.of_current, &mut self.next);
        true
    }
}

/// t = b − A x, rows in parallel.
fn residual(a: &CsrMatrix, b: &[f64], x: &[f64], t: &mut [f64]) {
    t.par_chunks_mut(BLOCK).enumerate().for_each(|(bk, out)| {
        let o = bk * BLOCK;
        a.rows_dot(o, x, out);
        for (k, ti) in out.iter_mut().enumerate() {
            *ti = b[o + k] - *ti;
        }
    });
}

/// `sweeps` damped-Jacobi sweeps from x = 0 (a symmetric polynomial in A).
fn jacobi_sweeps(a: &CsrMatrix, b: &[f64], s: &[f64], x: &mut [f64], t: &mut [f64], sweeps: usize) {
    x.par_iter_mut()
        .zip(b.par_iter().zip(s.par_iter()))
        .for_each(|(x, (b, s))| *x = s * b);
    for _ in 1..sweeps {
        residual(a, b, x, t);
        x.par_iter_mut()
            .zip(t.par_iter().zip(s.par_iter()))
            .for_each(|(x, (t, s))| *x += s * t);
    }
}

/// ρ(D_f⁻¹ A_f) by power iteration, where A_f keeps the off-diagonal
/// entries for which `keep(i, j, a_ij)` holds and lumps the others into the
/// diagonal. Uses `v` and `w` as scratch. A 10 % margin covers the
/// underestimate of a few iterations (the smoother then stays convergent,
/// ω_s ρ < 2, for an underestimate of up to a third). No upper clamp: the
/// Galerkin coarse matrices need not be diagonally dominant, so ρ may
/// exceed the Gershgorin bound 2 of the finest level.
fn spectral_radius(
    a: &CsrMatrix,
    v: &mut [f64],
    w: &mut [f64],
    keep: impl Fn(usize, usize, f64) -> bool + Sync,
) -> f64 {
    let n = a.n();
    if n == 0 {
        return 1.0;
    }
    // Deterministic, rough start vector.
    v.par_iter_mut().enumerate().for_each(|(i, x)| {
        let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        *x = (h as f64 / (1u64 << 24) as f64) - 0.5;
    });
    let mut lambda = 1.0;
    for it in 0..POWER_ITERATIONS {
        // w = D_f⁻¹ A_f v, and the largest |w_i| / max |v_i| (max is exact).
        w.par_chunks_mut(BLOCK).enumerate().for_each(|(bk, out)| {
            for (o, wi) in out.iter_mut().enumerate() {
                let i = bk * BLOCK + o;
                let mut d = 0.0;
                let mut s = 0.0;
                for (c, val) in a.entries(i) {
                    if c == i {
                        d += val;
                    } else if keep(i, c, val) {
                        s += val * v[c];
                    } else {
                        d += val;
                    }
                }
                *wi = if d > 0.0 { v[i] + s / d } else { v[i] };
            }
        });
        let vmax = v.par_iter().map(|x| x.abs()).reduce(|| 0.0, f64::max);
        let wmax = w.par_iter().map(|x| x.abs()).reduce(|| 0.0, f64::max);
        if vmax == 0.0 || wmax == 0.0 || !wmax.is_finite() {
            break;
        }
        if it + 1 == POWER_ITERATIONS {
            lambda = wmax / vmax;
        }
        let scale = 1.0 / wmax;
        v.par_iter_mut()
            .zip(w.par_iter())
            .for_each(|(x, y)| *x = y * scale);
    }
    (1.1 * lambda).max(0.5)
}

/// Greedy aggregation in index order; returns the number of aggregates and
/// leaves in `agg` the aggregate of each unknown.
fn aggregate(a: &CsrMatrix, diag: &[f64], agg: &mut Vec<u32>) -> usize {
    const FREE: u32 = u32::MAX;
    const LATE: u32 = 1 << 31;
    let n = a.n();
    set_len(agg, n, FREE);
    let row = |i: usize| {
        a.entries(i)
            .filter(move |&(c, v)| c != i && v != 0.0 && v * v >= THETA * THETA * diag[i] * diag[c])
    };
    let mut nc: u32 = 0;
    // Pass 1: a root whose strong neighbours are all free takes them all.
    for i in 0..n {
        if agg[i] != FREE || row(i).any(|(c, _)| agg[c] != FREE) {
            continue;
        }
        agg[i] = nc;
        for (c, _) in row(i) {
            agg[c] = nc;
        }
        nc += 1;
    }
    // Pass 2: a free unknown joins the pass-1 aggregate it is most strongly
    // connected to (marked LATE so that it does not recruit others).
    for i in 0..n {
        if agg[i] != FREE {
            continue;
        }
        let mut best: Option<(f64, u32)> = None;
        for (c, v) in row(i) {
            let g = agg[c];
            if g != FREE && g & LATE == 0 && best.is_none_or(|(bv, _)| v.abs() > bv) {
                best = Some((v.abs(), g));
            }
        }
        if let Some((_, g)) = best {
            agg[i] = g | LATE;
        }
    }
    // Pass 3: what is left forms aggregates with its free strong neighbours.
    for i in 0..n {
        if agg[i] != FREE {
            continue;
        }
        agg[i] = nc;
        for (c, _) in row(i) {
            if agg[c] == FREE {
                agg[c] = nc;
            }
        }
        nc += 1;
    }
    agg.par_iter_mut().for_each(|g| *g &= !LATE);
    nc as usize
}

/// P = (I − ω D_f⁻¹ A_f) P̂ with P̂ the aggregates' indicator (SA step 3).
fn smoothed_prolongator(
    a: &CsrMatrix,
    diag: &[f64],
    agg: &[u32],
    omega: f64,
    p: &mut CsrMatrix,
    buf: &mut Vec<(u32, f64)>,
    counts: &mut Vec<usize>,
) {
    let n = a.n();
    set_len_for_overwrite(buf, a.nnz(), (0, 0.0));
    set_len(counts, n, 0);
    // Row i into its slot of `buf` (a row of P has at most as many entries
    // as the row of A), then sorted by aggregate and merged in place; the
    // unused tail is marked with column u32::MAX.
    let rp = &a.row_ptr;
    par_fill_rows(rp, &mut buf[..], |i, out| {
        let mut d = 0.0;
        let mut k = 0;
        for (c, v) in a.entries(i) {
            if c == i {
                d += v;
            } else if v != 0.0 && v * v >= THETA * THETA * diag[i] * diag[c] {
                out[k] = (agg[c], v);
                k += 1;
            } else {
                d += v;
            }
        }
        let d = if d > 0.0 { d } else { diag[i] };
        let f = omega / d;
        for e in &mut out[..k] {
            e.1 *= -f;
        }
        // The diagonal of A_f: (1 − ω) on the own aggregate.
        out[k] = (agg[i], 1.0 - omega);
        k += 1;
        let row = &mut out[..k];
        row.sort_unstable_by_key(|e| e.0);
        let mut m = 0;
        for j in 0..k {
            if m > 0 && row[m - 1].0 == row[j].0 {
                row[m - 1].1 += row[j].1;
            } else {
                row[m] = row[j];
                m += 1;
            }
        }
        for e in &mut out[m..] {
            *e = (u32::MAX, 0.0);
        }
    });
    let buf = &*buf;
    counts.par_iter_mut().enumerate().for_each(|(i, c)| {
        *c = buf[rp[i]..rp[i + 1]]
            .iter()
            .take_while(|e| e.0 != u32::MAX)
            .count();
    });
    p.row_ptr.clear();
    room(&mut p.row_ptr, n + 1);
    p.row_ptr.push(0);
    for (i, c) in counts.iter().enumerate() {
        let last = p.row_ptr[i];
        p.row_ptr.push(last + c);
    }
    set_len_for_overwrite(&mut p.cols, p.row_ptr[n], 0);
    set_len_for_overwrite(&mut p.vals, p.row_ptr[n], 0.0);
    let prp = &p.row_ptr;
    par_fill_rows(prp, (&mut p.cols[..], &mut p.vals[..]), |i, row| {
        copy_entries(&buf[rp[i]..], row);
    });
}

/// r = pᵀ (p has `nc` columns); rows of r list fine indices in order.
fn transpose(p: &CsrMatrix, nc: usize, r: &mut CsrMatrix, cursor: &mut Vec<usize>) {
    set_len(&mut r.row_ptr, nc + 1, 0);
    for &c in &p.cols {
        r.row_ptr[c as usize + 1] += 1;
    }
    for c in 0..nc {
        r.row_ptr[c + 1] += r.row_ptr[c];
    }
    set_len_for_overwrite(&mut r.cols, p.nnz(), 0);
    set_len_for_overwrite(&mut r.vals, p.nnz(), 0.0);
    cursor.clear();
    room(cursor, nc);
    cursor.extend_from_slice(&r.row_ptr[..nc]);
    for i in 0..p.n() {
        for (c, v) in p.entries(i) {
            let k = &mut cursor[c];
            r.cols[*k] = i as u32;
            r.vals[*k] = v;
            *k += 1;
        }
    }
}

/// c = a b (b has `ncols` columns), Gustavson's row-by-row product with one
/// dense accumulator per stripe of rows; columns sorted within each row.
fn spgemm(a: &CsrMatrix, b: &CsrMatrix, ncols: usize, c: &mut CsrMatrix, stripes: &mut [Stripe]) {
    let n = a.n();
    let len = n.div_ceil(STRIPES).max(1);
    set_len(&mut c.row_ptr, n + 1, 0);
    c.row_ptr[1..]
        .par_chunks_mut(len)
        .zip(stripes.par_iter_mut())
        .enumerate()
        .for_each(|(s, (cnt, st))| {
            set_len(&mut st.acc, ncols, 0.0);
            set_len(&mut st.mark, ncols, u32::MAX);
            st.out.clear();
            for (o, ci) in cnt.iter_mut().enumerate() {
                let i = s * len + o;
                st.touched.clear();
                for (j, va) in a.entries(i) {
                    for (col, vb) in b.entries(j) {
                        if st.mark[col] != i as u32 {
                            st.mark[col] = i as u32;
                            st.acc[col] = va * vb;
                            st.touched.push(col as u32);
                        } else {
                            st.acc[col] += va * vb;
                        }
                    }
                }
                st.touched.sort_unstable();
                let Stripe {
                    acc, touched, out, ..
                } = st;
                if out.capacity() < out.len() + touched.len() {
                    out.reserve(out.len() / 8 + touched.len());
                }
                out.extend(touched.iter().map(|&col| (col, acc[col as usize])));
                *ci = touched.len();
            }
        });
    for i in 0..n {
        c.row_ptr[i + 1] += c.row_ptr[i];
    }
    set_len_for_overwrite(&mut c.cols, c.row_ptr[n], 0);
    set_len_for_overwrite(&mut c.vals, c.row_ptr[n], 0.0);
    let (rp, st) = (&c.row_ptr, &*stripes);
    par_fill_rows(rp, (&mut c.cols[..], &mut c.vals[..]), |i, row| {
        let s = i / len;
        copy_entries(&st[s].out[rp[i] - rp[s * len]..], row);
    });
}

/// Copies the first entries of `from` into the columns and values of a row.
fn copy_entries(from: &[(u32, f64)], (cols, vals): (&mut [u32], &mut [f64])) {
    for ((c, v), e) in cols.iter_mut().zip(vals.iter_mut()).zip(from) {
        *c = e.0;
        *v = e.1;
    }
}
