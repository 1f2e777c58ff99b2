//! Criterion benchmarks of the clearance to the union of boxes (`cargo bench --bench union`).
//!
//! - `union/block_1000_n200`: `Problem::<3>::path_clearance` (the union prepared included) of an
//!   N = 200 path curving through a 10 × 10 × 10 block of touching unit cubes.
//! - `union/seam_n10000`: a path along the seam of two touching 2 × 4 × 4 boxes at N = 10 000.
//! - `union/squares_900_n200`: `Trajectory::path_clearance` (every obstacle's value, 2D) of an
//!   N = 200 path through a 30 × 30 block of unit squares.
//! - `union/seed`: `Trajectory::path_clearance` of the seed config's seed guess (one obstacle).
//!
//! Nothing here asserts on time; BENCHMARKS.md quotes the medians.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use plan::model::aabb::Aabb;
use plan::model::clearance::Rect;
use plan::model::guess::bang_bang_guess;
use plan::model::problem::Problem;
use plan::model::trajectory::Trajectory;
use plan::model::trajectory::control_index;

/// A 3D problem holding `boxes` and the path rolled out from (p, v) under constant `a`.
fn spatial(
    boxes: Vec<Aabb<3>>,
    p: [f64; 3],
    v: [f64; 3],
    a: [f64; 3],
    dt: f64,
    steps: usize,
) -> (Problem<3>, Vec<f64>) {
    let mut problem = Problem { obstacles: boxes, ..Problem::at_rest(steps, dt, p, [0.0; 3], 10.0) };
    problem.start[1] = v;
    let mut z = vec![0.0; problem.variables()];
    z[..3].copy_from_slice(&p);
    z[3..6].copy_from_slice(&v);
    for k in 0..steps {
        let u = control_index::<3>(2, k);
        z[u..u + 3].copy_from_slice(&a);
    }
    problem.roll_out(&mut z);
    (problem, z)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("union");
    let mut cubes = Vec::new();
    for x in 0..10 {
        for y in 0..10 {
            for z in 0..10 {
                let lo = [x as f64, y as f64, z as f64];
                cubes.push(Aabb { min: lo, max: lo.map(|c| c + 1.0) });
            }
        }
    }
    let (block, z) = spatial(cubes, [-1.0, 2.0, 3.0], [2.4, 1.0, 1.6], [0.0, -0.3, -0.5], 0.05, 200);
    group.bench_function("block_1000_n200", |b| b.iter(|| black_box(block.path_clearance(black_box(&z)))));

    let seam = vec![Aabb { min: [0.0; 3], max: [2.0, 4.0, 4.0] }, Aabb { min: [2.0, 0.0, 0.0], max: [4.0; 3] }];
    let (seam, z) = spatial(seam, [2.0, -1.0, 2.0], [0.0, 1.0, 0.0], [0.0; 3], 6.0 / 10_000.0, 10_000);
    group.bench_function("seam_n10000", |b| b.iter(|| black_box(seam.path_clearance(black_box(&z)))));

    let squares: Vec<Rect> = (0..900)
        .map(|i| {
            let (x, y) = ((i % 30) as f64, (i / 30) as f64);
            Rect { min: [x, y], max: [x + 1.0, y + 1.0] }
        })
        .collect();
    let mut t = Trajectory { steps: 200, dt: 0.2, z: vec![0.0; 6 * 200 + 4], intervals: Vec::new() };
    for k in 0..=200 {
        let tk = k as f64 * 0.2;
        t.z[6 * k..6 * k + 4].copy_from_slice(&[
            -2.0 + 1.0 * tk,
            3.0 + 0.7 * tk - 0.01 * tk * tk,
            1.0,
            0.7 - 0.02 * tk,
        ]);
        if k < 200 {
            t.z[6 * k + 4..6 * k + 6].copy_from_slice(&[0.0, -0.02]);
        }
    }
    group.bench_function("squares_900_n200", |b| b.iter(|| black_box(t.path_clearance(black_box(&squares)))));

    let seed = Problem::seed();
    let guess = Trajectory { steps: seed.steps, dt: seed.dt, z: bang_bang_guess(&seed), intervals: Vec::new() };
    group.bench_function("seed", |b| b.iter(|| black_box(guess.path_clearance(black_box(&seed.obstacles)))));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
