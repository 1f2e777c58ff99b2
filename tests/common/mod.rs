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

/// The full symmetric matrix `obj_factor`·∇²f (λ = 0) from an NLP's sparse lower triangle,
/// checking that every entry is in the lower triangle.
pub fn dense_hessian<P: plan::nlp::Nlp>(nlp: &P, x: &[f64], obj_factor: f64) -> Vec<Vec<f64>> {
    let nnz = nlp.hessian_nonzeros();
    let (mut rows, mut cols, mut values) = (vec![-1; nnz], vec![-1; nnz], vec![f64::NAN; nnz]);
    nlp.hessian_structure(&mut rows, &mut cols);
    nlp.hessian_values(x, obj_factor, &vec![0.0; nlp.constraints()], &mut values);
    let n = x.len();
    let mut h = vec![vec![0.0; n]; n];
    for e in 0..nnz {
        let (r, c) = (rows[e] as usize, cols[e] as usize);
        assert!(r >= c, "entry {e} ({r},{c}) is not in the lower triangle");
        h[r][c] += values[e];
        if r != c {
            h[c][r] += values[e];
        }
    }
    h
}

/// Finite-difference step for a variable of magnitude |x|.
pub fn step(x: f64) -> f64 {
    1e-6 * x.abs().max(1.0)
}
