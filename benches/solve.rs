//! Criterion benchmarks for plan (`cargo bench --bench solve`).
//!
//! - `callbacks/N`: the cost of one iteration's worth of Rust callback work on the seed problem
//!   at the seed initial guess, through the `Nlp` trait: objective + gradient + constraint values
//!   + Jacobian values + Hessian values (N = 20 and N = 2000).
//! - `solve/N`: one full `strategy::solve::solve_once` (Ipopt included): N = 20 is `Problem::seed()`
//!   (configs/default.toml); N = 200, 2000, 20000 keep T = 5 s (dt = 5/N). N = 20000 runs with
//!   criterion's minimum of 10 samples; set `PLAN_BENCH_SKIP_20000=1` to leave it out.
//!
//! Criterion reports medians and confidence intervals; nothing here asserts on time.
//! The whole-process comparison against CasADi and the bare-C floor is `bench/run.sh`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use plan::model::problem::Problem;
use plan::strategy::SolveRequest;
use plan::strategy::solve::solve_once;
use plan::transcription::nlp::{MultipleShooting, Nlp};

/// The seed problem with N steps over the seed's 5 s horizon.
fn seed_with_steps(steps: usize) -> Problem {
    let mut problem = Problem::seed();
    if steps != problem.steps {
        problem.steps = steps;
        problem.dt = 5.0 / steps as f64;
    }
    problem
}

/// Buffers for one evaluation of every value callback.
struct Buffers {
    grad: Vec<f64>,
    g: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    lambda: Vec<f64>,
}

impl Buffers {
    fn new(nlp: &MultipleShooting<'_>) -> Buffers {
        Buffers {
            grad: vec![0.0; nlp.variables()],
            g: vec![0.0; nlp.constraints()],
            jac: vec![0.0; nlp.jacobian_nonzeros()],
            hess: vec![0.0; nlp.hessian_nonzeros()],
            lambda: vec![0.0; nlp.constraints()],
        }
    }
}

/// One iteration's callbacks: f, ∇f, g, Jacobian values, Hessian values.
fn evaluate_all(nlp: &MultipleShooting<'_>, x: &[f64], b: &mut Buffers) -> f64 {
    let f = nlp.objective(x);
    nlp.gradient(x, &mut b.grad);
    nlp.constraint_values(x, &mut b.g);
    nlp.jacobian_values(x, &mut b.jac);
    nlp.hessian_values(x, 1.0, &b.lambda, &mut b.hess);
    f
}

fn bench_callbacks(c: &mut Criterion) {
    let mut group = c.benchmark_group("callbacks");
    for steps in [20usize, 2000] {
        let problem = seed_with_steps(steps);
        let nlp = MultipleShooting::new(&problem);
        let x = nlp.initial_guess();
        let mut buffers = Buffers::new(&nlp);
        group.throughput(Throughput::Elements(steps as u64));
        group.bench_with_input(BenchmarkId::from_parameter(steps), &steps, |bencher, _| {
            bencher.iter(|| black_box(evaluate_all(&nlp, black_box(&x), &mut buffers)));
        });
    }
    group.finish();
}

fn bench_solve(c: &mut Criterion) {
    let request = SolveRequest::default();
    let mut group = c.benchmark_group("solve");
    for (steps, samples, seconds) in [(20usize, 60, 5u64), (200, 30, 8), (2000, 10, 15)] {
        let problem = seed_with_steps(steps);
        // Flat sampling: every sample runs the same number of solves (long routines).
        group.sampling_mode(SamplingMode::Flat);
        group.sample_size(samples).measurement_time(Duration::from_secs(seconds));
        group.throughput(Throughput::Elements(steps as u64));
        group.bench_with_input(BenchmarkId::from_parameter(steps), &problem, |bencher, problem| {
            bencher.iter(|| {
                let solution = solve_once(black_box(problem), &request).expect("solve");
                black_box(solution.outcome.iterations)
            });
        });
    }
    if std::env::var_os("PLAN_BENCH_SKIP_20000").is_none() {
        // About 6-8 s per solve on the 2-core bench machine: 10 flat samples of one solve each
        // (criterion's minimum), after a single warm-up solve.
        let problem = seed_with_steps(20000);
        group.sampling_mode(SamplingMode::Flat);
        group.sample_size(10).measurement_time(Duration::from_secs(90)).warm_up_time(Duration::from_millis(1));
        group.throughput(Throughput::Elements(20000));
        group.bench_with_input(BenchmarkId::from_parameter(20000), &problem, |bencher, problem| {
            bencher.iter(|| {
                let solution = solve_once(black_box(problem), &request).expect("solve");
                black_box(solution.outcome.iterations)
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench_callbacks, bench_solve);
criterion_main!(benches);
