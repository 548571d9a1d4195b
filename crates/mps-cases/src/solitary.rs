//! The solitary wave of `docs/method.md` §6: elevation η(x), the two
//! horizontal velocity profiles of the initial condition, and the celerity.
//!
//! One home for the formulas, used by the scene builder (the initial
//! condition) and by the verification suite (the analytical reference).

use crate::scene::SolitaryVelocity;

/// A solitary wave of height H on still water of depth h, crest at x0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolitaryWave {
    /// Still-water depth h, m.
    pub depth: f64,
    /// Wave height H above still water, m.
    pub height: f64,
    /// Crest position x0, m.
    pub crest_x: f64,
}

impl SolitaryWave {
    /// Length scale k = sqrt(4 h³ / (3 H)) of the sech² profile, m.
    pub fn length_scale(&self) -> f64 {
        let h = self.depth;
        (4.0 * h * h * h / (3.0 * self.height)).sqrt()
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

    /// The horizontal velocity of `profile` at x, m/s.
    pub fn velocity(&self, profile: SolitaryVelocity, g: f64, x: f64) -> f64 {
        match profile {
            SolitaryVelocity::Paper => self.velocity_paper(g, x),
            SolitaryVelocity::MassConsistent => self.velocity_permanent_form(g, x),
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
        let paper = WAVE.velocity(SolitaryVelocity::Paper, g, 2.0);
        let permanent = WAVE.velocity(SolitaryVelocity::MassConsistent, g, 2.0);
        assert!((paper / permanent - (1.0f64 + 0.2 / 0.5).sqrt()).abs() < 1e-12);
        assert!((WAVE.celerity(g) - (g * 0.7).sqrt()).abs() < 1e-15);
    }
}
