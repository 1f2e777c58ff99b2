//! The picture of a plan shown in projections (D = 3, `super::render_svg`): its plane panels
//! stacked (a top view x–y and a side view x–z, each as high as its scene at equal scale) above
//! the speed |v| against time over the exact continuous motion.
//!
//! The speed is the norm of a velocity linear in time on each interval, v(τ) = v_k + u_k·τ: a
//! convex function whose maximum is at a knot and whose minimum is at τ* = −v_k·u_k/|u_k|²
//! when that lies inside. The curve is sampled [`PATH_SAMPLES_PER_SEGMENT`] times per interval
//! and passes through the knots and through each interval's minimum exactly.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    BOUND_BOTH, FONT, Glyph, PATH, PATH_SAMPLES_PER_SEGMENT, PlotError, View, WIDTH, draw_error, draw_legend,
    draw_mesh, draw_view, headed, padded_spans, panel_chart, short, view_bounds,
};
use crate::model::kinematics::{velocity_after, velocity_of};
use crate::model::problem::Problem;
use crate::model::trajectory::Trajectory;

/// Panel titles (also what the tests look for).
pub const TITLE_TOP: &str = "top view (x–y)";
pub const TITLE_SIDE: &str = "side view (x–z)";
pub const TITLE_SPEED: &str = "speed against time";
pub const LEGEND_SPEED: &str = "|v| (exact)";

/// Height of the heading, the speed panel, and a plane panel's caption, legend, axis labels
/// and margins (its plotting area comes on top), pixels.
const HEADING: u32 = 50;
const SPEED_PANEL: u32 = 330;
const VIEW_OVERHEAD: u32 = 130;
/// Width of a plane panel's plotting area: the picture less the chart's margins and y labels.
const PLOT_WIDTH: u32 = WIDTH - 10 - 32 - 64;
/// A plane panel's plotting area is between these fractions of its width high (the scene's own
/// aspect ratio where that lies between them), so that neither view takes the whole picture.
const VIEW_ASPECT: [f64; 2] = [0.2, 1.0];

/// Draws into `svg` the two views `[top, side]` stacked under the heading (`title`, `banner`)
/// and the speed panel of `trajectory` below them.
pub(super) fn render<const D: usize>(
    svg: &mut String,
    problem: &Problem<D>,
    trajectory: &Trajectory,
    [top, side]: [&View; 2],
    title: &str,
    banner: Option<&str>,
) -> Result<(), PlotError> {
    let speed = speed_points::<D>(trajectory, PATH_SAMPLES_PER_SEGMENT);
    let horizon = trajectory.time(trajectory.steps).max(f64::MIN_POSITIVE);
    let heights = [view_height(top), view_height(side)];
    let size = (WIDTH, HEADING + heights[0] + heights[1] + SPEED_PANEL);
    let root = SVGBackend::with_string(svg, size).into_drawing_area();
    let draw = || -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
        let body = headed(&root, title, banner)?;
        let (top_area, rest) = body.split_vertically(heights[0]);
        let (side_area, speed_area) = rest.split_vertically(heights[1]);
        draw_view(&captioned(&top_area, TITLE_TOP)?, top)?;
        draw_view(&captioned(&side_area, TITLE_SIDE)?, side)?;
        draw_speed(&captioned(&speed_area, TITLE_SPEED)?, &speed, horizon, problem.limits.max_speed)
    };
    draw().map_err(draw_error)?;
    root.present().map_err(draw_error)?;
    Ok(())
}

/// A panel's caption at its top; the area below it.
fn captioned<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    area.titled(caption, (FONT, 21).into_font().color(&BLACK))
}

/// The height of a plane panel showing `view` at equal scale across the picture's width.
fn view_height(view: &View) -> u32 {
    let [w, h] = padded_spans(view_bounds(view));
    let aspect = (h / w).clamp(VIEW_ASPECT[0], VIEW_ASPECT[1]);
    VIEW_OVERHEAD + (aspect * f64::from(PLOT_WIDTH)).round() as u32
}

/// (t, |v(t)|) along the exact motion of a plan in `D` dimensions: `per_segment` evenly spaced
/// points per interval, each interval's interior minimum inserted where it falls, and the last
/// knot.
pub(crate) fn speed_points<const D: usize>(trajectory: &Trajectory, per_segment: usize) -> Vec<(f64, f64)> {
    let per_segment = per_segment.max(1);
    let norm = |v: [f64; D]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
    let stages = trajectory.stages::<D>();
    let mut points = Vec::with_capacity(trajectory.steps * (per_segment + 1) + 1);
    if stages.order() != 2 {
        // Jerk or snap input: the speed of the chain's exact velocity, evenly sampled.
        for k in 0..trajectory.steps {
            for i in 0..per_segment {
                let tau = trajectory.interval(k) * i as f64 / per_segment as f64;
                points.push((trajectory.time(k) + tau, norm(trajectory.link_at::<D>(k, 1, tau))));
            }
        }
        points.push((trajectory.time(trajectory.steps), norm(stages.velocity(trajectory.steps))));
        return points;
    }
    for k in 0..trajectory.steps {
        let (t_k, dt) = (trajectory.time(k), trajectory.interval(k));
        let (v, a) = (velocity_of(&stages.state(k)), stages.control(k));
        let a2: f64 = a.iter().map(|c| c * c).sum();
        let vertex = -(0..D).map(|i| v[i] * a[i]).sum::<f64>() / a2;
        let vertex = (a2 > 0.0 && vertex > 0.0 && vertex < dt).then_some(vertex);
        for i in 0..per_segment {
            let tau = dt * i as f64 / per_segment as f64;
            let next = dt * (i + 1) as f64 / per_segment as f64;
            points.push((t_k + tau, norm(velocity_after(v, a, tau))));
            if let Some(m) = vertex.filter(|&m| m > tau && m < next) {
                points.push((t_k + m, norm(velocity_after(v, a, m))));
            }
        }
    }
    points.push((trajectory.time(trajectory.steps), norm(stages.velocity(trajectory.steps))));
    points
}

/// The speed panel: |v| against time, and the limit dashed when there is one.
fn draw_speed<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    samples: &[(f64, f64)],
    horizon: f64,
    limit: Option<f64>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut legend = vec![(Glyph::Line(PATH, 2), LEGEND_SPEED.to_string())];
    if let Some(s) = limit {
        legend.push((Glyph::Dashed(BOUND_BOTH), format!("max_speed = {} m/s", short(s))));
    }
    let legend_height = draw_legend(area, &legend)?;
    let chart_area = area.margin(legend_height, 0, 0, 0);
    let peak = samples.iter().map(|s| s.1).chain(limit).filter(|s| s.is_finite()).fold(0.0, f64::max);
    let peak = if peak > 0.0 { peak } else { 1.0 };
    let mut chart = panel_chart(&chart_area).build_cartesian_2d(0.0..horizon, 0.0..1.15 * peak)?;
    draw_mesh(&mut chart, "t [s]", "speed [m/s]")?;
    if let Some(s) = limit {
        chart.draw_series(DashedLineSeries::new(vec![(0.0, s), (horizon, s)], 7, 5, BOUND_BOTH.stroke_width(2)))?;
    }
    chart.draw_series(LineSeries::new(samples.iter().copied(), PATH.stroke_width(2)))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::plot::render_svg;
    use crate::model::aabb::Aabb;
    use crate::model::problem::{CostScale, SolverSettings, Weights};
    use crate::model::trajectory::state_index;

    /// The pillar scene with a bang-bang trajectory rolled out from the start.
    fn pillar() -> (Problem<3>, Vec<f64>) {
        let problem = Problem {
            max_accel: [3.0, 3.0, 2.0],
            limits: Default::default(),
            weights: Weights {
                control: 0.1,
                smoothness: 0.5,
                terminal: 600.0,
                obstacle: 500.0,
                scale: CostScale::PerStep,
            },
            obstacles: vec![Aabb { min: [4.0, -1.0, 0.0], max: [6.0, 1.0, 6.0] }],
            alpha: 10.0,
            guess_accel: [1.5, 1.2, 0.4],
            initial_trajectory: None,
            solver: SolverSettings { max_iter: 10, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
            start: [[0.0, 0.0, 1.0], [-1.0, 0.3, 0.0]].into(),
            goal: [[10.0, 1.0, 1.5], [0.0; 3]].into(),
            ..Problem::at_rest(8, 0.5, [0.0; 3], [0.0; 3], 1.0)
        };
        let mut z = crate::model::guess::bang_bang_guess(&problem);
        problem.roll_out(&mut z);
        (problem, z)
    }

    fn trajectory(problem: &Problem<3>, z: &[f64]) -> Trajectory {
        Trajectory { steps: problem.steps, dt: problem.dt, z: z.to_vec(), intervals: Vec::new() }
    }

    #[test]
    fn the_speed_curve_passes_through_the_knots_and_each_intervals_exact_minimum() {
        let (problem, z) = pillar();
        let points = speed_points::<3>(&trajectory(&problem, &z), 4);
        assert!(points.windows(2).all(|w| w[0].0 < w[1].0), "times increase");
        let speed_at = |k: usize| {
            let x = state_index::<3>(2, k);
            (0..3).map(|i| z[x + 3 + i].powi(2)).sum::<f64>().sqrt()
        };
        for k in 0..=problem.steps {
            let t = k as f64 * problem.dt;
            let p = points.iter().find(|p| (p.0 - t).abs() < 1e-12).expect("a sample at every knot");
            assert!((p.1 - speed_at(k)).abs() < 1e-12, "knot {k}");
        }
        // Per interval: a fine sampling never goes below the curve's lowest point, and gets there.
        let mut inserted = 0;
        for k in 0..problem.steps {
            let (t0, t1) = (k as f64 * problem.dt, (k + 1) as f64 * problem.dt);
            let ours =
                points.iter().filter(|p| p.0 >= t0 && p.0 <= t1 + 1e-12).map(|p| p.1).fold(f64::INFINITY, f64::min);
            let fine = (0..=4000)
                .map(|j| problem.motion_at(&z, k, problem.dt * j as f64 / 4000.0).1)
                .map(|v| v.iter().map(|c| c * c).sum::<f64>().sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!(ours <= fine + 1e-12 && fine - ours < 1e-6, "interval {k}: {ours} vs {fine}");
            inserted += points.iter().filter(|p| p.0 > t0 && p.0 < t1).count() - 3;
        }
        assert!(inserted > 0, "the bang-bang switch slows down inside an interval");
        assert!(points.len() == problem.steps * 4 + 1 + inserted);
    }

    #[test]
    fn the_picture_has_three_panels_and_the_projections_of_the_path() {
        let (problem, z) = pillar();
        let svg = render_svg(&problem, &trajectory(&problem, &z), None, None, None).unwrap();
        for text in [TITLE_TOP, TITLE_SIDE, TITLE_SPEED, LEGEND_SPEED, "x [m]", "y [m]", "z [m]", "speed [m/s]", "#0"] {
            assert!(svg.contains(text), "missing {text:?}");
        }
        assert!(!svg.contains("max_speed"));
        let path_polylines = svg
            .lines()
            .filter(|l| l.contains("<polyline") && l.contains("stroke=\"#1F5FBF\""))
            .map(|l| l.split("points=\"").nth(1).unwrap().split('"').next().unwrap().split_whitespace().count())
            .filter(|&n| n > 2)
            .collect::<Vec<_>>();
        let path = problem.steps * PATH_SAMPLES_PER_SEGMENT + 1;
        assert_eq!(&path_polylines[..2], &[path, path], "top and side view");
        assert_eq!(path_polylines.len(), 3, "and the speed");
        let fill = "fill=\"#E8A27C\"";
        assert_eq!(svg.lines().filter(|l| l.trim_start().starts_with("<rect") && l.contains(fill)).count(), 2);
        let short_z = trajectory(&problem, &z[..z.len() - 1]);
        assert!(matches!(render_svg(&problem, &short_z, None, None, None), Err(PlotError::LengthMismatch { .. })));
    }

    #[test]
    fn a_speed_limit_is_drawn_dashed_with_its_value() {
        let (problem, z) = pillar();
        let samples = speed_points::<3>(&trajectory(&problem, &z), 4);
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (WIDTH, SPEED_PANEL)).into_drawing_area();
            draw_speed(&root, &samples, 4.0, Some(2.5)).unwrap();
            root.present().unwrap();
        }
        assert!(svg.contains("max_speed = 2.500 m/s"));
        assert!(svg.matches("stroke=\"#606060\"").count() > 3, "a dashed line of several pieces");
    }
}
