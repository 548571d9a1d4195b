//! # mps-verify
//!
//! The verification harness of the MPS solver (`docs/method.md` §7–9), library half:
//!
//! - [`metrics`]: error measures (RMSE, relative RMSE), linear interpolation
//!   that refuses to extrapolate, observed order of convergence, Richardson
//!   extrapolation and Roache's grid convergence index, least-squares
//!   polynomials and the Pareto front of a speed–accuracy study;
//! - [`reference`](mod@reference): the laboratory run-up data on a vertical wall (Chan &
//!   Street 1970, Fig. 11), read from its self-describing CSV;
//! - [`plot`]: PNG line charts and particle-field pictures with an embedded
//!   font, so plots need no system fonts.
//!
//! The `mps-verify` binary runs the benchmarks and writes `reports/`.
#![deny(missing_docs)]

pub mod metrics;
pub mod plot;
pub mod reference;
pub mod report;
pub mod suite;
pub mod theory;
