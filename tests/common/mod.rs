//! Helpers shared by the integration tests: a seeded generator and shared test problems.
#![allow(dead_code)] // each test crate uses its own subset

use plan::clearance::Rect;
use plan::problem::Problem;

/// SplitMix64: a tiny seeded generator, so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The seed problem with a second rectangle, and a lighter obstacle weight so the penalty's
/// curvature and the quadratic terms are on similar scales for finite differences.
pub fn two_obstacles() -> Problem {
    let mut p = Problem::seed();
    p.obstacles.push(Rect { min: [6.5, 6.0], max: [8.0, 7.5] });
    p.weights.obstacle = 50.0;
    p
}
