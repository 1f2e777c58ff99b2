//! The clearance of the exact path to the union of many boxes (issue 19, deliverable 3), in 2D
//! and 3D, against an oracle written here: the signed distance of a point to the union from a
//! cell decomposition (the grid of every box coordinate per axis; a cell is solid when its centre
//! is in a box; the depth of a point is its distance to the nearest empty cell, unbounded ones
//! included), and the path's minimum by dense sampling. The reported clearance must never be above
//! the sampled minimum and at most the sampling's Lipschitz slack below it; its sign must be the
//! oracle's.

use plan::model::aabb::Aabb;
use plan::model::clearance::Rect;
use plan::model::problem::Problem;
use plan::model::trajectory::Trajectory;
use proptest::prelude::*;

/// The oracle: boxes as (min, max) and the empty cells of their coordinate grid.
struct Oracle<const D: usize> {
    boxes: Vec<([f64; D], [f64; D])>,
    empty: Vec<([f64; D], [f64; D])>,
}

impl<const D: usize> Oracle<D> {
    fn new(boxes: &[([f64; D], [f64; D])]) -> Self {
        let cuts: Vec<Vec<f64>> = (0..D)
            .map(|a| {
                let mut c: Vec<f64> = boxes.iter().flat_map(|b| [b.0[a], b.1[a]]).collect();
                c.sort_by(f64::total_cmp);
                c.dedup();
                c
            })
            .collect();
        // Interval j of axis a: (cuts[j-1], cuts[j]), unbounded at both ends.
        let interval = |a: usize, j: usize| {
            let lo = if j == 0 { f64::NEG_INFINITY } else { cuts[a][j - 1] };
            let hi = if j == cuts[a].len() { f64::INFINITY } else { cuts[a][j] };
            (lo, hi)
        };
        let mut empty = Vec::new();
        let mut index = [0usize; D];
        'cells: loop {
            let cell: [(f64, f64); D] = std::array::from_fn(|a| interval(a, index[a]));
            let solid = cell.iter().all(|c| c.0.is_finite() && c.1.is_finite()) && {
                let centre: [f64; D] = std::array::from_fn(|a| 0.5 * (cell[a].0 + cell[a].1));
                boxes.iter().any(|b| (0..D).all(|a| b.0[a] < centre[a] && centre[a] < b.1[a]))
            };
            if !solid {
                empty.push((std::array::from_fn(|a| cell[a].0), std::array::from_fn(|a| cell[a].1)));
            }
            for a in 0..D {
                index[a] += 1;
                if index[a] <= cuts[a].len() {
                    continue 'cells;
                }
                index[a] = 0;
            }
            break;
        }
        Oracle { boxes: boxes.to_vec(), empty }
    }

    fn gap(p: &[f64; D], b: &([f64; D], [f64; D])) -> f64 {
        (0..D).map(|a| (b.0[a] - p[a]).max(p[a] - b.1[a]).max(0.0).powi(2)).sum::<f64>().sqrt()
    }

    /// Signed distance to the union: outside the distance to the nearest box, inside minus the
    /// distance to the nearest empty cell.
    fn sd(&self, p: [f64; D]) -> f64 {
        let outside = self.boxes.iter().map(|b| Self::gap(&p, b)).fold(f64::INFINITY, f64::min);
        if outside > 0.0 { outside } else { -self.empty.iter().map(|c| Self::gap(&p, c)).fold(f64::INFINITY, f64::min) }
    }
}

/// A path as (p, v, a) per interval of length dt: p + v·τ + ½·a·τ².
#[derive(Debug, Clone)]
struct Path<const D: usize> {
    dt: f64,
    steps: Vec<([f64; D], [f64; D], [f64; D])>,
}

impl<const D: usize> Path<D> {
    /// Rolls `accel` out from (p, v): the states of the exact double integrator.
    fn roll(p: [f64; D], v: [f64; D], dt: f64, accel: &[[f64; D]]) -> Self {
        let (mut p, mut v) = (p, v);
        let mut steps = Vec::new();
        for a in accel {
            steps.push((p, v, *a));
            p = std::array::from_fn(|i| p[i] + v[i] * dt + 0.5 * a[i] * dt * dt);
            v = std::array::from_fn(|i| v[i] + a[i] * dt);
        }
        Path { dt, steps }
    }

    fn at(&self, k: usize, tau: f64) -> [f64; D] {
        let (p, v, a) = self.steps[k];
        std::array::from_fn(|i| p[i] + v[i] * tau + 0.5 * a[i] * tau * tau)
    }

    /// Largest speed on the path (a Lipschitz constant of the position in time).
    fn speed(&self) -> f64 {
        let norm = |v: [f64; D]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        self.steps
            .iter()
            .map(|(_, v, a)| norm(*v).max(norm(std::array::from_fn(|i| v[i] + a[i] * self.dt))))
            .fold(0.0, f64::max)
    }

    /// The smallest oracle distance over `m` samples per interval, and the slack to the true
    /// minimum (half a sample spacing times the speed).
    fn sampled(&self, oracle: &Oracle<D>, m: usize) -> (f64, f64) {
        let mut best = f64::INFINITY;
        for k in 0..self.steps.len() {
            for j in 0..=m {
                best = best.min(oracle.sd(self.at(k, self.dt * j as f64 / m as f64)));
            }
        }
        (best, 0.5 * self.speed() * self.dt / m as f64)
    }

    /// The stage-major vector z = [x_0, u_0, …, x_N] with x = (p, v).
    fn z(&self) -> Vec<f64> {
        let mut z = Vec::new();
        for (p, v, a) in &self.steps {
            z.extend_from_slice(p);
            z.extend_from_slice(v);
            z.extend_from_slice(a);
        }
        let (p, v, a) = *self.steps.last().unwrap();
        let dt = self.dt;
        z.extend((0..D).map(|i| p[i] + v[i] * dt + 0.5 * a[i] * dt * dt));
        z.extend((0..D).map(|i| v[i] + a[i] * dt));
        z
    }
}

/// The 3D problem holding `boxes` with the path's horizon (only what the clearance reads).
fn problem_3d(boxes: &[([f64; 3], [f64; 3])], path: &Path<3>) -> Problem<3> {
    Problem {
        obstacles: boxes.iter().map(|&(min, max)| Aabb { min, max }).collect(),
        ..Problem::at_rest(path.steps.len(), path.dt, path.steps[0].0, [0.0; 3], 10.0)
    }
}

/// The 3D clearance (certified bound, exact flag) checked against the oracle; returns the bound.
fn check_3d(boxes: &[([f64; 3], [f64; 3])], path: &Path<3>, samples: usize, what: &str) -> f64 {
    let c = problem_3d(boxes, path).path_clearance(&path.z()).expect("boxes and steps");
    let oracle = Oracle::new(boxes);
    let (sampled, slack) = path.sampled(&oracle, samples);
    let scale = 1.0 + boxes.iter().flat_map(|b| b.0.iter().chain(&b.1)).fold(0.0f64, |m, x| m.max(x.abs()));
    let eps = 1e-9 * scale.max(1.0) * 1e-3 + 1e-9;
    assert!(c.distance <= sampled + eps, "{what}: {c:?} above the sampled minimum {sampled}");
    assert!(
        c.distance >= sampled - slack - eps,
        "{what}: {c:?} far below the sampled minimum {sampled} (slack {slack})"
    );
    assert!(c.distance <= c.attained, "{what}: {c:?}");
    assert!(c.exact, "{what}: reported as a bound: {c:?}");
    // The sign: negative exactly when a sample is strictly inside.
    assert_eq!(c.distance < 0.0, sampled < 0.0 || c.attained < 0.0, "{what}: sign {c:?} vs sampled {sampled}");
    // The point reported is on the path at the attained value.
    assert!((oracle.sd(c.position) - c.attained).abs() <= eps + 1e-12 * scale, "{what}: {c:?}");
    c.distance
}

fn unit_cubes(nx: usize, ny: usize, nz: usize, offset: f64) -> Vec<([f64; 3], [f64; 3])> {
    let mut boxes = Vec::new();
    for x in 0..nx {
        for y in 0..ny {
            for z in 0..nz {
                let lo = [x as f64 + offset, y as f64 + offset, z as f64 + offset];
                boxes.push((lo, lo.map(|c| c + 1.0)));
            }
        }
    }
    boxes
}

/// A straight path at constant velocity from `from` over `steps` intervals of `dt`.
fn straight(from: [f64; 3], velocity: [f64; 3], dt: f64, steps: usize) -> Path<3> {
    Path::roll(from, velocity, dt, &vec![[0.0; 3]; steps])
}

#[test]
fn twenty_unit_cubes_5x2x2_path_one_metre_deep_along_the_axis() {
    // Before: 0.0 and collision-free (a cluster above MAX_EXACT_UNION_CLUSTER = 16).
    let boxes = unit_cubes(5, 2, 2, 0.0);
    let path = straight([-1.0, 1.0, 1.0], [1.0, 0.0, 0.0], 0.35, 20);
    let d = check_3d(&boxes, &path, 200, "5x2x2 along the axis");
    assert!((d + 1.0).abs() <= 1e-9, "{d}");
    // Curved, through the block's seams: a parabola in z crossing z = 1.
    let bent = Path::roll([-1.0, 0.9, 0.4], [1.2, 0.05, 1.2], 0.3, &[[0.0, 0.0, -0.4]; 20]);
    check_3d(&boxes, &bent, 200, "5x2x2 parabola");
}

#[test]
fn eighteen_unit_cubes_3x3x2() {
    let boxes = unit_cubes(3, 3, 2, 0.0);
    // Through the middle along x at z = 1: 1 m deep (top and bottom), from x = 1 to 2.
    let d = check_3d(&boxes, &straight([-1.0, 1.5, 1.0], [1.0, 0.0, 0.0], 0.25, 20), 200, "3x3x2 along x");
    assert!((d + 1.0).abs() <= 1e-9, "{d}");
    // Diagonally through the block's centre edge (1.5, 1.5, 1): depth 1 there.
    let d = check_3d(&boxes, &straight([-0.5, -0.5, 1.0], [1.0, 1.0, 0.0], 0.2, 20), 200, "3x3x2 diagonal");
    assert!((d + 1.0).abs() <= 1e-9, "{d}");
    // Along the outer face z = 2 (touching, never inside): exactly 0, collision-free.
    let d = check_3d(&boxes, &straight([-1.0, 1.3, 2.0], [1.0, 0.1, 0.0], 0.25, 20), 100, "3x3x2 on top");
    assert_eq!(d, 0.0);
}

#[test]
fn two_touching_2x4x4_boxes_crossed_through_the_middle_at_n_10000() {
    let boxes = [([0.0, 0.0, 0.0], [2.0, 4.0, 4.0]), ([2.0, 0.0, 0.0], [4.0, 4.0, 4.0])];
    // Along the seam x = 2 at z = 2, across y: 2 m deep at (2, 2, 2). Before: 0.0.
    let n = 10_000;
    let path = straight([2.0, -1.0, 2.0], [0.0, 1.0, 0.0], 6.0 / n as f64, n);
    let d = check_3d(&boxes, &path, 2, "seam at N = 10 000");
    assert!((d + 2.0).abs() <= 1e-9, "{d}");
    // Across the seam (along x at the centre): 2 m deep where it crosses x = 2.
    let path = straight([-1.0, 2.0, 2.0], [1.0, 0.0, 0.0], 6.0 / n as f64, n);
    let d = check_3d(&boxes, &path, 2, "across the seam at N = 10 000");
    assert!((d + 2.0).abs() <= 1e-9, "{d}");
}

#[test]
fn huge_coordinates_keep_the_depth() {
    let offset = 1e6;
    let boxes = unit_cubes(5, 2, 2, offset);
    let path = straight([offset - 1.0, offset + 1.0, offset + 1.0], [1.0, 0.0, 0.0], 0.35, 20);
    let c = problem_3d(&boxes, &path).path_clearance(&path.z()).unwrap();
    assert!((c.distance + 1.0).abs() <= 1e-6 && c.exact, "{c:?}");
    check_3d(&boxes, &path, 50, "5x2x2 at 1e6");
    let seam = [
        ([offset, offset, offset], [offset + 2.0, offset + 4.0, offset + 4.0]),
        ([offset + 2.0, offset, offset], [offset + 4.0, offset + 4.0, offset + 4.0]),
    ];
    let path = straight([offset + 2.0, offset - 1.0, offset + 2.0], [0.0, 1.0, 0.0], 0.1, 60);
    let d = check_3d(&seam, &path, 20, "seam at 1e6");
    assert!((d + 2.0).abs() <= 1e-6, "{d}");
}

/// 10 × 10 × 10 unit cubes, N = 200 through the block (slow in a debug build: the release
/// stage runs it; BENCHMARKS.md times it).
#[test]
#[ignore]
fn voxel_block_of_a_thousand_cubes() {
    let boxes = unit_cubes(10, 10, 10, 0.0);
    // In at one corner region, curving through the middle, out the far side.
    let path = Path::roll([-1.0, 2.0, 3.0], [2.4, 1.0, 1.6], 0.05, &[[0.0, -0.3, -0.5]; 200]);
    let d = check_3d(&boxes, &path, 20, "10^3 block");
    assert!(d < -2.0, "{d}");
    let d = check_3d(&boxes, &straight([-1.0, 5.0, 5.0], [0.06, 0.0, 0.0], 1.0, 200), 20, "10^3 axis");
    assert!((d + 5.0).abs() <= 1e-9, "{d}");
}

/// Random boxes on a quarter-metre grid, each touching, overlapping, nested in or apart from an
/// earlier one.
fn boxes_strategy<const D: usize>(count: usize) -> impl Strategy<Value = Vec<([f64; D], [f64; D])>> {
    let one = (prop::array::uniform::<_, D>(-8i32..8), prop::array::uniform::<_, D>(1i32..8), 0usize..4, any::<u8>());
    prop::collection::vec(one, 1..count).prop_map(|raw| {
        let mut boxes: Vec<([f64; D], [f64; D])> = Vec::new();
        for (corner, size, relation, pick) in raw {
            let q = |x: i32| x as f64 * 0.25;
            let mut lo: [f64; D] = corner.map(q);
            let size: [f64; D] = size.map(q);
            if let Some(&(blo, bhi)) = boxes.get(pick as usize % boxes.len().max(1)) {
                let axis = pick as usize % D;
                match relation {
                    0 => lo[axis] = bhi[axis],                                  // touching on a face
                    1 => lo = std::array::from_fn(|a| 0.5 * (blo[a] + bhi[a])), // overlapping
                    2 => {
                        // nested
                        lo = blo;
                        let hi = std::array::from_fn(|a| blo[a] + 0.5 * (bhi[a] - blo[a]));
                        boxes.push((lo, hi));
                        continue;
                    }
                    _ => {}
                }
            }
            boxes.push((lo, std::array::from_fn(|a| lo[a] + size[a])));
        }
        boxes
    })
}

fn path_strategy<const D: usize>() -> impl Strategy<Value = Path<D>> {
    let v = || prop::array::uniform::<_, D>(-3.0f64..3.0);
    (prop::array::uniform::<_, D>(-2.5f64..2.5), v(), prop::collection::vec(v(), 1..5), 0.1f64..0.6, any::<bool>())
        .prop_map(|(p, v, accel, dt, grid)| {
            // Half the paths start on the grid and move along an axis (seams, faces).
            if grid {
                let p = p.map(|x| (x * 4.0).round() / 4.0);
                let mut v0 = [0.0; D];
                v0[0] = v[0];
                Path::roll(p, v0, dt, &vec![[0.0; D]; accel.len()])
            } else {
                Path::roll(p, v, dt, &accel)
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    #[test]
    fn random_3d_unions(boxes in boxes_strategy::<3>(10), path in path_strategy::<3>()) {
        check_3d(&boxes, &path, 300, "random 3D");
    }

    #[test]
    fn random_2d_unions(boxes in boxes_strategy::<2>(14), path in path_strategy::<2>()) {
        let rects: Vec<Rect> = boxes.iter().map(|&(min, max)| Rect { min, max }).collect();
        let trajectory = Trajectory { steps: path.steps.len(), dt: path.dt, z: path.z(), intervals: Vec::new() };
        let per = trajectory.path_clearance(&rects);
        let got = per.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
        let oracle = Oracle::new(&boxes);
        let (sampled, slack) = path.sampled(&oracle, 400);
        prop_assert!(got <= sampled + 1e-9, "{got} above the sampled minimum {sampled}");
        prop_assert!(got >= sampled - slack - 1e-9, "{got} far below the sampled minimum {sampled}");
        // The reported point is on the path at the reported value, and the sign is the oracle's.
        let closest = per.iter().min_by(|a, b| a.distance.total_cmp(&b.distance)).unwrap();
        let there = oracle.sd(closest.position);
        prop_assert!((there - got).abs() <= 1e-9, "{} at {:?} where the oracle says {}", got, closest.position, there);
        prop_assert_eq!(got < 0.0, there < 0.0 || sampled < 0.0, "sign: {} vs {} / {}", got, there, sampled);
        for c in &per {
            // Each obstacle's value is at most its sampled c_i (distance outside it, the union's
            // depth inside it).
            let (lo, hi) = boxes[c.obstacle];
            let mut worst = f64::INFINITY;
            for k in 0..path.steps.len() {
                for j in 0..=100 {
                    let p = path.at(k, path.dt * j as f64 / 100.0);
                    let own = Oracle::<2>::gap(&p, &(lo, hi));
                    worst = worst.min(if own > 0.0 { own } else { oracle.sd(p) });
                }
            }
            prop_assert!(c.distance <= worst + 1e-9, "obstacle {}: {} above a sample {}", c.obstacle, c.distance, worst);
        }
    }
}

/// A path straight along the seam y = 2 of a 2 × 4 block of eight touching unit squares (found by
/// a new user: the branch and bound halved every interval towards machine precision and the run
/// never ended, `--max-seconds` or not). The true minimum is −1 (the point (1, 2), 1 m from every
/// side of the block but y's); plan must end at once and report at most that, and at most 1e-6 m
/// below it, saying whether the value is exact or a certified bound.
#[test]
fn a_path_along_the_seam_of_touching_squares_ends_with_the_depth_or_a_certified_bound() {
    use crate::common::harness::{Sandbox, json};
    let mut config = String::from(
        "[horizon]\nsteps = 20\ndt = 0.5\n[start]\nposition = [-3.0, 2]\n[goal]\nposition = [5.0, 2]\n\
         [limits]\nmax_accel = 30.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 0.0\n",
    );
    for x in 0..2 {
        for y in 0..4 {
            config += &format!("[[obstacles]]\nmin = [{x}, {y}]\nmax = [{}, {}]\n", x + 1, y + 1);
        }
    }
    let sandbox = Sandbox::new();
    let path = sandbox.write("seam.toml", &config);
    sandbox.plan(&["--config", &path, "--out", "t.csv", "--summary", "s.json", "-q"]).expect_code(0);
    let summary = json(&sandbox.read("s.json"));
    let clearance = summary["path_clearance"].as_f64().unwrap();
    assert!((-1.0 - 1e-6..=-1.0 + 1e-9).contains(&clearance), "path_clearance {clearance}, the truth is -1");
    let exact = summary["path_clearance_exact"].as_bool().unwrap();
    let said =
        summary["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("certified lower bound"));
    assert!(exact || said, "a bound must be said to be one: {summary}");
}
