//! Pinning of ungrounded groups (`docs/method.md` §5): a connected group of
//! unknowns with no coupling to a fixed value (a droplet whose particles all
//! look interior, a sealed box) leaves A singular; fixing one unknown of the
//! group at 0 makes it positive definite again.

use super::{CsrMatrix, LinearSystem};

/// The unknowns pinned by the last [`Pinning::pin`], and its scratch.
#[derive(Debug, Clone, Default)]
pub struct Pinning {
    /// The pinned unknowns, one per ungrounded group (its lowest index).
    pub pinned: Vec<u32>,
    grounded: Vec<bool>,
    stack: Vec<u32>,
}

impl Pinning {
    /// No unknown pinned.
    pub fn clear(&mut self) {
        self.pinned.clear();
    }

    /// Pins one unknown of every group that has no Dirichlet coupling
    /// (`dirichlet[u]`: A_uu − Σ_c |A_uc|, the coupling of row u to fixed
    /// values), so that A stays positive definite: the pinned row and column
    /// become the identity's and b_u = 0.
    pub fn pin(&mut self, sys: &mut LinearSystem, dirichlet: &[f64]) {
        let m = sys.n();
        let a = &mut sys.matrix;
        self.grounded.clear();
        self.grounded.resize(m, false);
        self.stack.clear();
        // Relative threshold: a coupling below round-off of the diagonal is none.
        for (u, (&dw, &d)) in dirichlet.iter().zip(&sys.diag).enumerate().take(m) {
            if dw > 1e-12 * d {
                self.grounded[u] = true;
                self.stack.push(u as u32);
            }
        }
        flood(a, &mut self.grounded, &mut self.stack);
        self.pinned.clear();
        for u in 0..m {
            if self.grounded[u] {
                continue;
            }
            // Mark u's whole group first, then pin u: identity row and
            // column, p_u = 0.
            self.grounded[u] = true;
            self.stack.push(u as u32);
            flood(a, &mut self.grounded, &mut self.stack);
            self.pinned.push(u as u32);
            for k in a.row_ptr[u]..a.row_ptr[u + 1] {
                let c = a.cols[k] as usize;
                if c == u {
                    a.vals[k] = 1.0;
                } else {
                    a.vals[k] = 0.0;
                    for e in a.row_ptr[c]..a.row_ptr[c + 1] {
                        if a.cols[e] as usize == u {
                            a.vals[e] = 0.0;
                        }
                    }
                }
            }
            sys.diag[u] = 1.0;
            sys.rhs[u] = 0.0;
        }
    }
}

/// Marks every unknown connected to one on `stack` through nonzero
/// off-diagonal entries.
fn flood(a: &CsrMatrix, mark: &mut [bool], stack: &mut Vec<u32>) {
    while let Some(u) = stack.pop() {
        for (c, v) in a.entries(u as usize) {
            if !mark[c] && v != 0.0 {
                mark[c] = true;
                stack.push(c as u32);
            }
        }
    }
}
