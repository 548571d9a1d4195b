//! The solitary wave of `docs/method.md` §6: elevation η(x) of either
//! width, the velocity fields of the initial condition, and the celerity.
//!
//! One home for the formulas, used by the scene builder (the initial
//! condition) and by the verification suite (the analytical reference).

use crate::scene::{SolitaryProfile, SolitaryVelocity};

/// A solitary wave of height H on still water of depth h, crest at x0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolitaryWave {
    /// Still-water depth h, m.
    pub depth: f64,
    /// Wave height H above still water, m.
    pub height: f64,
    /// Crest position x0, m.
    pub crest_x: f64,
    /// The width of the sech² profile.
    pub profile: SolitaryProfile,
}

impl SolitaryWave {
    /// The first-order (Boussinesq) wave of height H on depth h, crest at x0.
    pub fn first_order(depth: f64, height: f64, crest_x: f64) -> Self {
        Self {
            depth,
            height,
            crest_x,
            profile: SolitaryProfile::FirstOrder,
        }
    }

    /// Length scale k of the sech² profile, m: sqrt(4 h³ / (3 H)) to first
    /// order, sqrt(4 h² (h + H) / (3 H)) for Serre's wave (method §6).
    pub fn length_scale(&self) -> f64 {
        let h = self.depth;
        let top = match self.profile {
            SolitaryProfile::FirstOrder => h,
            SolitaryProfile::Serre => h + self.height,
        };
        (4.0 * h * h * top / (3.0 * self.height)).sqrt()
    }

    /// Slope dη/dx = −2 η tanh((x − x0) / k) / k.
    pub fn slope(&self, x: f64) -> f64 {
        let k = self.length_scale();
        -2.0 * self.eta(x) * ((x - self.crest_x) / k).tanh() / k
    }

    /// Elevation η(x) = H / cosh²((x − x0) / k) above still water, m.
    pub fn eta(&self, x: f64) -> f64 {
        let c = ((x - self.crest_x) / self.length_scale()).cosh();
        self.height / (c * c)
    }

    /// Distance from the crest at which η falls to `fraction` of H, m:
    /// k acosh(1 / sqrt(fraction)) (acosh(10) k for 1 %, docs/method.md §7.5).
    pub fn tail_distance(&self, fraction: f64) -> f64 {
        self.length_scale() * (1.0 / fraction.sqrt()).acosh()
    }

    /// Long-wave celerity c = sqrt(g (h + H)), m/s, for gravity `g` (m/s²).
    pub fn celerity(&self, g: f64) -> f64 {
        (g * (self.depth + self.height)).sqrt()
    }

    /// The paper's horizontal velocity u = (η / h) sqrt(g h), m/s.
    pub fn velocity_paper(&self, g: f64, x: f64) -> f64 {
        let h = self.depth;
        self.eta(x) / h * (g * h).sqrt()
    }

    /// The permanent-form (mass-consistent) horizontal velocity
    /// u = c η / (h + η), m/s: mass conservation in the frame moving with
    /// the crest.
    pub fn velocity_permanent_form(&self, g: f64, x: f64) -> f64 {
        let eta = self.eta(x);
        self.celerity(g) * eta / (self.depth + eta)
    }

    /// The velocity (u, v) of `field` at (x, y), m/s, y above the bed's
    /// wall row (the height from which h is counted).
    pub fn velocity(&self, field: SolitaryVelocity, g: f64, x: f64, y: f64) -> (f64, f64) {
        match field {
            SolitaryVelocity::Paper => (self.velocity_paper(g, x), 0.0),
            SolitaryVelocity::MassConsistent => (self.velocity_permanent_form(g, x), 0.0),
            SolitaryVelocity::DivergenceFree => {
                // ∂u/∂x + ∂v/∂y = 0 with v = 0 on the bed; at the surface
                // v = (u − c) dη/dx, the kinematic condition of a wave of
                // permanent form (method §6).
                let (h, eta) = (self.depth, self.eta(x));
                let du_dx = self.celerity(g) * h * self.slope(x) / ((h + eta) * (h + eta));
                (self.velocity_permanent_form(g, x), -y * du_dx)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WAVE: SolitaryWave = SolitaryWave {
        depth: 0.5,
        height: 0.2,
        crest_x: 2.0,
        profile: SolitaryProfile::FirstOrder,
    };

    #[test]
    fn the_crest_is_at_x0_and_the_half_height_at_k_acosh_sqrt2() {
        assert_eq!(WAVE.eta(2.0), 0.2);
        let half = WAVE.length_scale() * 2f64.sqrt().acosh();
        assert!((WAVE.eta(2.0 + half) - 0.1).abs() < 1e-12);
        assert!((WAVE.eta(2.0 - half) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_tail_distance_of_one_percent_is_acosh_10_over_k() {
        // k = sqrt(3 H / (4 h³)) in the closed form; length_scale is 1 / k.
        let k = (3.0 * 0.2 / (4.0 * 0.5f64.powi(3))).sqrt();
        let d = WAVE.tail_distance(0.01);
        assert!((d - 10f64.acosh() / k).abs() < 1e-12, "{d}");
        assert!((WAVE.eta(2.0 + d) - 0.002).abs() < 1e-12);
        assert!((WAVE.eta(2.0 - d) - 0.002).abs() < 1e-12);
    }

    #[test]
    fn the_two_velocities_differ_by_sqrt_1_plus_h_over_h_at_the_crest() {
        let g = 9.81;
        let paper = WAVE.velocity(SolitaryVelocity::Paper, g, 2.0, 0.3).0;
        let permanent = WAVE
            .velocity(SolitaryVelocity::MassConsistent, g, 2.0, 0.3)
            .0;
        assert!((paper / permanent - (1.0f64 + 0.2 / 0.5).sqrt()).abs() < 1e-12);
        assert!((WAVE.celerity(g) - (g * 0.7).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn the_slope_is_the_derivative_of_eta() {
        for x in [0.5, 1.7, 2.0, 2.4, 3.9] {
            let d = 1e-6;
            let fd = (WAVE.eta(x + d) - WAVE.eta(x - d)) / (2.0 * d);
            assert!(
                (WAVE.slope(x) - fd).abs() < 1e-8,
                "{x}: {} {fd}",
                WAVE.slope(x)
            );
        }
    }

    #[test]
    fn serres_wave_is_wider_by_sqrt_1_plus_h_over_h() {
        let serre = SolitaryWave {
            profile: SolitaryProfile::Serre,
            ..WAVE
        };
        let ratio = serre.length_scale() / WAVE.length_scale();
        assert!(
            (ratio - (1.0f64 + 0.2 / 0.5).sqrt()).abs() < 1e-12,
            "{ratio}"
        );
    }

    #[test]
    fn the_divergence_free_field_has_no_divergence_and_follows_the_surface() {
        let g = 9.81;
        for profile in [SolitaryProfile::FirstOrder, SolitaryProfile::Serre] {
            let wave = SolitaryWave { profile, ..WAVE };
            let field = |x, y| wave.velocity(SolitaryVelocity::DivergenceFree, g, x, y);
            let d = 1e-6;
            for x in [1.1, 1.8, 2.0, 2.3, 3.0] {
                for y in [0.0, 0.1, 0.45] {
                    let div = (field(x + d, y).0 - field(x - d, y).0) / (2.0 * d)
                        + (field(x, y + d).1 - field(x, y - d).1) / (2.0 * d);
                    assert!(div.abs() < 1e-7, "{profile:?} ({x}, {y}): {div}");
                }
                assert_eq!(field(x, 0.0).1, 0.0);
                // At the surface the flow is tangent to it in the frame
                // moving at c: v = (u − c) dη/dx.
                let (u, v) = field(x, wave.depth + wave.eta(x));
                let kinematic = (u - wave.celerity(g)) * wave.slope(x);
                assert!(
                    (v - kinematic).abs() < 1e-12,
                    "{profile:?} {x}: {v} {kinematic}"
                );
            }
        }
    }
}
