//! SVG pictures of a problem and its trajectory in any dimension `D`, one renderer
//! ([`render_svg`]): the plane panels (the x–y plane for D = 2; for D = 3 its projections, a top
//! view x–y and a side view x–z) and below them the controls against time (D = 2) or the speed
//! against time (D = 3, [`speed`]).
//!
//! Drawn with `plotters`' SVG backend only (no font or bitmap features): text goes into the SVG
//! as native `<text>` elements that the viewer lays out, so no system font library is needed.
//! A plane panel ([`View`], drawn by one function for the 2D plane and both 3D projections)
//! shows its plane at equal scale on both axes: obstacles (filled rectangles with their index),
//! the exact continuous path (the piecewise-quadratic motion sampled finely), the knots, the
//! start, the goal, and the point of minimum continuous clearance; with
//! `initial_guess.strategy = "global"` also the front-end's routes and the obstacles grown by
//! its margin, faintly behind everything else. The 2D controls panel shows a_x and a_y against
//! time as step functions with the bounds ±max_accel dashed. Legends are drawn in rows above
//! each panel so that they never cover the data.

pub mod speed;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

#[cfg(test)]
use crate::model::clearance::Rect;
use crate::model::lattice_routes::grown_boxes;
use crate::model::problem::Problem;
use crate::model::trajectory::{ObstacleClearance, Trajectory};
use crate::model::union::Union;
use crate::strategy::result::RouteSearch;

pub use speed::{LEGEND_SPEED, TITLE_SIDE, TITLE_SPEED, TITLE_TOP};

/// Picture size in pixels.
pub(crate) const WIDTH: u32 = 1000;
pub(crate) const HEIGHT: u32 = 1100;
/// Points per interval when drawing the continuous path.
pub(crate) const PATH_SAMPLES_PER_SEGMENT: usize = 20;

/// Fill of the obstacles (`#E8A27C` in the SVG); nothing else is filled with it as a `<rect>`.
pub const OBSTACLE_FILL: RGBColor = RGBColor(0xE8, 0xA2, 0x7C);
const OBSTACLE_EDGE: RGBColor = RGBColor(0xA0, 0x4A, 0x20);
/// Colour of the exact path (`#1F5FBF`), drawn 2 px wide.
pub const PATH: RGBColor = RGBColor(0x1F, 0x5F, 0xBF);
const KNOT: RGBColor = RGBColor(0x10, 0x30, 0x70);
const START: RGBColor = RGBColor(0x1A, 0x9E, 0x3A);
const GOAL: RGBColor = RGBColor(0xD0, 0x20, 0x20);
const CLEARANCE: RGBColor = RGBColor(0x90, 0x20, 0xB0);
/// Colour of the waypoints (`#C07800`): an outlined diamond each, labelled `w0`, `w1`, …
pub const WAYPOINT: RGBColor = RGBColor(0xC0, 0x78, 0x00);
const AX: RGBColor = RGBColor(0x1F, 0x5F, 0xBF);
const AY: RGBColor = RGBColor(0xE0, 0x7B, 0x00);
const AZ: RGBColor = RGBColor(0x2E, 0x8B, 0x57);
const BOUND_BOTH: RGBColor = RGBColor(0x60, 0x60, 0x60);
/// Colour (`#3C8D7E`), opacity and width of the global front-end's routes: one `<polyline>`
/// each, `opacity="0.45"`, `stroke-width="3"`.
pub const ROUTE: RGBColor = RGBColor(0x3C, 0x8D, 0x7E);
pub const ROUTE_OPACITY: f64 = 0.45;
pub const ROUTE_WIDTH: u32 = 3;
/// Opacity of the obstacles grown by the route margin: a `<polygon>` in [`OBSTACLE_FILL`] each,
/// under the obstacle, so the margin shows as a faint band around it.
pub const GROWN_OPACITY: f64 = 0.3;
const FONT: &str = "sans-serif";

/// Legend texts (also what the tests look for).
pub const LEGEND_PATH: &str = "path (exact)";
pub const LEGEND_KNOTS: &str = "knots";
pub const LEGEND_START: &str = "start";
pub const LEGEND_GOAL: &str = "goal";
pub const LEGEND_WAYPOINTS: &str = "waypoints";
pub const LEGEND_OBSTACLE: &str = "obstacle";
pub const LEGEND_CLEARANCE: &str = "min clearance";
pub const LEGEND_AX: &str = "a_x";
pub const LEGEND_AY: &str = "a_y";
pub const LEGEND_AZ: &str = "a_z";

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("the trajectory has {trajectory} steps but the problem has {problem}")]
    StepMismatch { trajectory: usize, problem: usize },
    #[error("the trajectory has {trajectory} numbers but the problem has {problem} variables")]
    LengthMismatch { trajectory: usize, problem: usize },
    #[error("cannot draw the plot: {0}")]
    Draw(String),
    #[error("cannot write the plot: {0}")]
    Write(#[from] std::io::Error),
}

fn draw_error<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The closest approach of the continuous path that the picture marks
/// ([`ObstacleClearance::closest`] of `Trajectory::path_clearance`); `None` without obstacles
/// or without a segment (a single point has no path to mark).
#[cfg(test)]
pub(crate) fn closest_approach(obstacles: &[Rect], trajectory: &Trajectory) -> Option<ObstacleClearance> {
    if trajectory.steps == 0 {
        return None;
    }
    ObstacleClearance::closest(&trajectory.path_clearance(obstacles))
}

/// The continuous path of a plan in `D` dimensions on the axes `[a, b]`: `per_segment` points
/// per interval from the exact quadratic, plus p_N.
pub(crate) fn path_points<const D: usize>(
    trajectory: &Trajectory,
    per_segment: usize,
    [a, b]: [usize; 2],
) -> Vec<(f64, f64)> {
    let per_segment = per_segment.max(1);
    let mut points = Vec::with_capacity(trajectory.steps * per_segment + 1);
    for k in 0..trajectory.steps {
        for i in 0..per_segment {
            let p = trajectory.link_at::<D>(k, 0, trajectory.interval(k) * i as f64 / per_segment as f64);
            points.push((p[a], p[b]));
        }
    }
    let p = trajectory.stages::<D>().position(trajectory.steps);
    points.push((p[a], p[b]));
    points
}

/// Ranges `[lo, hi]` per axis with equal scale for a plotting area of `(w, h)` pixels, centred
/// on the data bounds (which are padded by [`padded_spans`]).
fn equal_aspect_ranges(bounds: [[f64; 2]; 2], (w, h): (u32, u32)) -> [[f64; 2]; 2] {
    let mut span = padded_spans(bounds);
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    // Metres per pixel: the larger of the two, so both spans fit.
    let scale = (span[0] / w).max(span[1] / h);
    span = [scale * w, scale * h];
    let centre = [0.5 * (bounds[0][0] + bounds[0][1]), 0.5 * (bounds[1][0] + bounds[1][1])];
    [[centre[0] - 0.5 * span[0], centre[0] + 0.5 * span[0]], [centre[1] - 0.5 * span[1], centre[1] + 0.5 * span[1]]]
}

/// The spans of the data bounds per axis, each padded on both sides by 6 % of the larger span.
fn padded_spans(bounds: [[f64; 2]; 2]) -> [f64; 2] {
    let span = [bounds[0][1] - bounds[0][0], bounds[1][1] - bounds[1][0]];
    let pad = 0.06 * span[0].max(span[1]).max(1e-9);
    [span[0] + 2.0 * pad, span[1] + 2.0 * pad]
}

/// A legend glyph, drawn in pixel space.
#[derive(Clone, Copy)]
enum Glyph {
    Line(RGBColor, u32),
    /// A line at `opacity` (the routes).
    Faint(RGBColor, f64, u32),
    Dashed(RGBColor),
    Dot(RGBColor),
    Triangle(RGBColor),
    Cross(RGBColor),
    Ring(RGBColor),
    /// An outlined diamond (the waypoints).
    Diamond(RGBColor),
    /// A filled square drawn as a polygon, so that only obstacles are filled `<rect>`s.
    Swatch(RGBColor, RGBColor),
    /// A filled square at `opacity` with no outline (the grown obstacles).
    Band(RGBColor, f64),
}

fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    glyph: Glyph,
    (x, y): (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let square = vec![(x + 6, y - 7), (x + 22, y - 7), (x + 22, y + 7), (x + 6, y + 7)];
    match glyph {
        Glyph::Line(c, w) => area.draw(&PathElement::new(vec![(x, y), (x + 28, y)], c.stroke_width(w))),
        Glyph::Faint(c, opacity, w) => {
            area.draw(&PathElement::new(vec![(x, y), (x + 28, y)], c.mix(opacity).stroke_width(w)))
        }
        Glyph::Dashed(c) => {
            for i in 0..3 {
                let x0 = x + 11 * i;
                area.draw(&PathElement::new(vec![(x0, y), (x0 + 6, y)], c.stroke_width(2)))?;
            }
            Ok(())
        }
        Glyph::Dot(c) => area.draw(&Circle::new((x + 14, y), 3, c.filled())),
        Glyph::Triangle(c) => area.draw(&TriangleMarker::new((x + 14, y), 7, c.filled())),
        Glyph::Cross(c) => area.draw(&Cross::new((x + 14, y), 6, c.stroke_width(3))),
        Glyph::Ring(c) => area.draw(&Circle::new((x + 14, y), 7, c.stroke_width(2))),
        Glyph::Diamond(c) => area.draw(&PathElement::new(diamond((x + 14, y)), c.stroke_width(2))),
        Glyph::Swatch(fill, edge) => {
            area.draw(&Polygon::new(square.clone(), fill.filled()))?;
            let mut outline = square;
            outline.push((x + 6, y - 7));
            area.draw(&PathElement::new(outline, edge.stroke_width(1)))
        }
        Glyph::Band(fill, opacity) => area.draw(&Polygon::new(square, fill.mix(opacity).filled())),
    }
}

/// A closed diamond outline of half-diagonal 7 px around `(x, y)`, in pixels.
fn diamond((x, y): (i32, i32)) -> Vec<(i32, i32)> {
    vec![(x, y - 7), (x + 7, y), (x, y + 7), (x - 7, y), (x, y - 7)]
}

/// Height of one legend row, pixels.
const LEGEND_ROW: i32 = 34;

/// Estimated width of a legend entry: glyph 28 px + 6 px gap + ~7 px per character (the SVG
/// backend writes font-size 18/1.24 ≈ 14.5 px) + 26 px to the next entry.
fn legend_width(label: &str) -> i32 {
    28 + 6 + (7.0 * label.chars().count() as f64) as i32 + 26
}

/// A legend in centred rows at the top of `area`, as many as the entries need to fit its width
/// (in order; a row holds at least one entry). Returns the height it takes, in pixels.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Glyph, String)],
) -> Result<i32, DrawingAreaErrorKind<DB::ErrorType>> {
    let (w, _) = area.dim_in_pixel();
    let room = w as i32 - 8;
    let mut rows: Vec<&[(Glyph, String)]> = Vec::new();
    let (mut first, mut used) = (0, 0);
    for (i, (_, label)) in entries.iter().enumerate() {
        let width = legend_width(label);
        if i > first && used + width - 26 > room {
            rows.push(&entries[first..i]);
            (first, used) = (i, 0);
        }
        used += width;
    }
    rows.push(&entries[first..]);
    for (r, row) in rows.iter().enumerate() {
        draw_legend_row(area, LEGEND_ROW / 2 + 2 + LEGEND_ROW * r as i32, row)?;
    }
    Ok(LEGEND_ROW * rows.len() as i32)
}

/// A legend as one centred row at height `y` of `area`.
fn draw_legend_row<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    y: i32,
    entries: &[(Glyph, String)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = TextStyle::from((FONT, 18).into_font()).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let widths: Vec<i32> = entries.iter().map(|(_, s)| legend_width(s)).collect();
    let total: i32 = widths.iter().sum::<i32>() - 26;
    let (w, _) = area.dim_in_pixel();
    let mut x = ((w as i32 - total) / 2).max(4);
    for ((glyph, label), width) in entries.iter().zip(widths) {
        draw_glyph(area, *glyph, (x, y))?;
        area.draw_text(label, &style, (x + 34, y))?;
        x += width;
    }
    Ok(())
}

/// Short number for labels: 3 significant digits or so, no exponent for ordinary sizes.
fn short(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

/// Renders the picture of `problem` and `trajectory` (a plan in `D` = 2 or 3 dimensions) as SVG
/// text. `closest` is the trajectory's closest approach as the strategy already measured it
/// (`Start::obstacle_clearance`; the tests measure it with `closest_approach`). A `banner` (e.g.
/// "not converged: max_iterations") heads the picture in red, so a failed result that is drawn
/// anyway cannot pass for a good one. `routes` (the plan's `"global"` front-end, `Plan::routes`)
/// adds the routes and the grown obstacles behind the path; without it the picture is what it
/// was before routes existed, byte for byte. In 2D the plane sits above the controls panel; in
/// 3D the top and side views, each as high as its scene at equal scale, above the speed panel
/// (which draws `limits.max_speed`, when configured, dashed).
pub fn render_svg<const D: usize>(
    problem: &Problem<D>,
    trajectory: &Trajectory,
    closest: Option<ObstacleClearance<D>>,
    banner: Option<&str>,
    routes: Option<&RouteSearch<D>>,
) -> Result<String, PlotError> {
    const { assert!(D == 2 || D == 3, "a picture has 2 or 3 axes") };
    if trajectory.steps != problem.steps {
        return Err(PlotError::StepMismatch { trajectory: trajectory.steps, problem: problem.steps });
    }
    if trajectory.z.len() != problem.variables() {
        return Err(PlotError::LengthMismatch { trajectory: trajectory.z.len(), problem: problem.variables() });
    }
    let title = title(
        crate::model::free_time::trajectory_cost_terms(problem, trajectory).total(),
        closest.map(|c| c.distance),
        trajectory.terminal_position_error(&problem.goal),
    );
    let mut svg = String::new();
    if D == 2 {
        let view = projection(problem, trajectory, closest.as_ref(), [0, 1], routes);
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, problem, trajectory, &view, &title, banner).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    } else {
        let top = projection(problem, trajectory, closest.as_ref(), [0, 1], routes);
        let side = projection(problem, trajectory, closest.as_ref(), [0, 2], routes);
        speed::render(&mut svg, problem, trajectory, [&top, &side], &title, banner)?;
    }
    Ok(svg)
}

/// The picture's heading: the cost, the closest approach (when there are obstacles) and the
/// terminal error.
fn title(cost: f64, clearance: Option<f64>, terminal_error: f64) -> String {
    let mut title = format!("cost J = {}", short(cost));
    if let Some(c) = clearance {
        title.push_str(&format!("   ·   min clearance {} m", short(c)));
    }
    format!("{title}   ·   terminal error {} m", short(terminal_error))
}

/// The red banner over a picture of a result that is not what was asked for: "not converged:
/// STATUS" when the solve did not converge, "collides: the path enters an obstacle by D m" when
/// the exact path's clearance is negative, both (a line each) when both hold; `None` for a good
/// result. One
/// wording for every dimension, so a failed or colliding result drawn anyway cannot pass for a
/// good one.
pub fn banner(converged: bool, status: &str, path_clearance: f64) -> Option<String> {
    let mut parts = Vec::new();
    if !converged {
        parts.push(format!("not converged: {status}"));
    }
    if path_clearance < 0.0 {
        parts.push(format!("collides: the path enters an obstacle by {} m", short(-path_clearance)));
    }
    (!parts.is_empty()).then(|| parts.join("\n"))
}

/// Fills `root` white and writes the heading: the banner's lines (when there is one) in red, each
/// on a line of its own, then the title, so that neither is wider than the canvas; returns the area below it.
fn headed<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    banner: Option<&str>,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let mut below = root.clone();
    for line in banner.iter().flat_map(|b| b.lines()) {
        below = below.titled(&line.to_uppercase(), (FONT, 26).into_font().color(&RED))?;
    }
    below.titled(title, (FONT, 26).into_font().color(&BLACK))
}

fn draw<DB: DrawingBackend, const D: usize>(
    root: &DrawingArea<DB, Shift>,
    problem: &Problem<D>,
    trajectory: &Trajectory,
    view: &View,
    title: &str,
    banner: Option<&str>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let body = headed(root, title, banner)?;
    let (_, body_h) = body.dim_in_pixel();
    let (top, bottom) = body.split_vertically(body_h as i32 - 330);
    draw_view(&top, view)?;
    draw_controls(&bottom, problem, trajectory)?;
    Ok(())
}

/// A rectangle in a view's two axes, `[min, max]`.
type Footprint = ([f64; 2], [f64; 2]);

/// The point of minimum clearance as a view shows it.
struct Marker {
    /// The point of the path.
    at: (f64, f64),
    /// The nearest point of the obstacles' boundary (outside: of the union) to it.
    nearest: (f64, f64),
    distance: f64,
    time: f64,
    obstacle: usize,
    /// Put the label above the point instead of along the leader (a projection in which the
    /// leader is mostly out of the plane).
    label_up: bool,
}

/// The global front-end's results, drawn faintly behind the path.
struct RouteLayer {
    /// The obstacles grown by the margin (`model::routes::grown_obstacles`).
    grown: Vec<Footprint>,
    /// Each route's waypoints: start, the grown corners it turns at, goal.
    routes: Vec<Vec<(f64, f64)>>,
    margin: f64,
}

/// What one plane panel draws at equal scale: the 2D plane, or a projection of a 3D run.
struct View {
    /// The axis descriptions, horizontal then vertical.
    axes: [&'static str; 2],
    /// The obstacles (or their projections), labelled by index.
    boxes: Vec<Footprint>,
    /// The exact continuous path, sampled.
    path: Vec<(f64, f64)>,
    knots: Vec<(f64, f64)>,
    start: (f64, f64),
    goal: (f64, f64),
    /// The `[[waypoints]]`, in order.
    waypoints: Vec<(f64, f64)>,
    closest: Option<Marker>,
    routes: Option<RouteLayer>,
}

/// The axis descriptions of the views.
const AXES: [&str; 3] = ["x [m]", "y [m]", "z [m]"];

/// The view of `problem` and `trajectory` on the axes `axes` (0 = x, 1 = y, 2 = z): the plane
/// itself in 2D, a projection in 3D. The boxes as their projections, the exact path sampled, the
/// knots, start, goal, and the closest approach `clearance` with the nearest point of the
/// union's boundary to it; with `routes`, the routes and the grown boxes.
fn projection<const D: usize>(
    problem: &Problem<D>,
    trajectory: &Trajectory,
    clearance: Option<&ObstacleClearance<D>>,
    axes: [usize; 2],
    routes: Option<&RouteSearch<D>>,
) -> View {
    let [a, b] = axes;
    let project = |p: [f64; D]| (p[a], p[b]);
    let footprint = |r: &crate::model::aabb::Aabb<D>| ([r.min[a], r.min[b]], [r.max[a], r.max[b]]);
    let stages = trajectory.stages::<D>();
    let closest = clearance.map(|c| {
        let p = c.position;
        // The nearest point of the union's boundary (outside: of the union).
        let q = Union::new(&problem.obstacles).nearest_boundary_point(p);
        let (at, nearest) = (project(p), project(q));
        // In a projection the leader may be mostly out of the plane: then the label goes above.
        let leader = (at.0 - nearest.0).hypot(at.1 - nearest.1);
        let label_up = D > 2 && leader < 0.5 * c.distance.abs();
        Marker { at, nearest, distance: c.distance, time: c.time, obstacle: c.obstacle, label_up }
    });
    let (start, goal) = (problem.start[0], problem.goal[0]);
    let routes = routes.map(|search| RouteLayer {
        grown: grown_boxes(&problem.obstacles, start, goal, search.margin).iter().map(footprint).collect(),
        routes: search.routes.iter().map(|r| r.waypoints.iter().map(|&w| project(w)).collect()).collect(),
        margin: search.margin,
    });
    View {
        axes: [AXES[a], AXES[b]],
        boxes: problem.obstacles.iter().map(footprint).collect(),
        path: path_points::<D>(trajectory, PATH_SAMPLES_PER_SEGMENT, axes),
        knots: (0..=trajectory.steps).map(|k| project(stages.position(k))).collect(),
        start: project(start),
        goal: project(goal),
        waypoints: problem.waypoints.iter().map(|w| project(w.position)).collect(),
        closest,
        routes,
    }
}

/// The data bounds of a view, `[[x_lo, x_hi], [y_lo, y_hi]]`: path, start, goal, obstacles,
/// and the grown obstacles and routes when drawn; at least 1 m on an axis with no extent.
fn view_bounds(view: &View) -> [[f64; 2]; 2] {
    let mut bounds = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    let mut include = |x: f64, y: f64| {
        if x.is_finite() && y.is_finite() {
            bounds[0] = [bounds[0][0].min(x), bounds[0][1].max(x)];
            bounds[1] = [bounds[1][0].min(y), bounds[1][1].max(y)];
        }
    };
    view.path.iter().for_each(|&(x, y)| include(x, y));
    include(view.start.0, view.start.1);
    include(view.goal.0, view.goal.1);
    view.waypoints.iter().for_each(|&(x, y)| include(x, y));
    let grown = view.routes.iter().flat_map(|r| &r.grown);
    for (min, max) in view.boxes.iter().chain(grown) {
        include(min[0], min[1]);
        include(max[0], max[1]);
    }
    for &(x, y) in view.routes.iter().flat_map(|r| &r.routes).flatten() {
        include(x, y);
    }
    if !bounds[0][0].is_finite() {
        bounds = [[-1.0, 1.0], [-1.0, 1.0]];
    }
    for b in &mut bounds {
        if b[1] - b[0] < 1e-9 {
            *b = [b[0] - 0.5, b[1] + 0.5];
        }
    }
    bounds
}

fn draw_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut legend = vec![
        (Glyph::Line(PATH, 2), LEGEND_PATH.to_string()),
        (Glyph::Dot(KNOT), LEGEND_KNOTS.to_string()),
        (Glyph::Triangle(START), LEGEND_START.to_string()),
        (Glyph::Cross(GOAL), LEGEND_GOAL.to_string()),
    ];
    if !view.waypoints.is_empty() {
        legend.push((Glyph::Diamond(WAYPOINT), LEGEND_WAYPOINTS.to_string()));
    }
    if !view.boxes.is_empty() {
        legend.push((Glyph::Swatch(OBSTACLE_FILL, OBSTACLE_EDGE), LEGEND_OBSTACLE.to_string()));
    }
    if view.closest.is_some() {
        legend.push((Glyph::Ring(CLEARANCE), LEGEND_CLEARANCE.to_string()));
    }
    if let Some(layer) = &view.routes {
        let routes = match layer.routes.len() {
            0 => "no route".to_string(),
            n => format!("routes ({n})"),
        };
        legend.push((Glyph::Faint(ROUTE, ROUTE_OPACITY, ROUTE_WIDTH), routes));
        legend
            .push((Glyph::Band(OBSTACLE_FILL, GROWN_OPACITY), format!("obstacles grown by {} m", short(layer.margin))));
    }
    let legend_height = draw_legend(area, &legend)?;
    let chart_area = area.margin(legend_height, 0, 0, 0);
    let bounds = view_bounds(view);

    // Measure the plotting area (building draws nothing without a caption), then fix the ranges.
    let plot_dims = panel_chart(&chart_area).build_cartesian_2d(0.0..1.0, 0.0..1.0)?.plotting_area().dim_in_pixel();
    let [xr, yr] = equal_aspect_ranges(bounds, plot_dims);
    let mut chart = panel_chart(&chart_area).build_cartesian_2d(xr[0]..xr[1], yr[0]..yr[1])?;
    draw_mesh(&mut chart, view.axes[0], view.axes[1])?;

    // The grown obstacles, under the obstacles: a faint band of the margin around each.
    if let Some(r) = &view.routes {
        let grown: Vec<Footprint> = if r.grown.len() > MAP_SCALE_BOXES {
            covered_pixels(&r.grown, [xr, yr], plot_dims).into_iter().map(|(a, b)| ([a.0, a.1], [b.0, b.1])).collect()
        } else {
            r.grown.clone()
        };
        for (min, max) in &grown {
            let corners = vec![(min[0], min[1]), (max[0], min[1]), (max[0], max[1]), (min[0], max[1])];
            chart.draw_series(std::iter::once(Polygon::new(corners, OBSTACLE_FILL.mix(GROWN_OPACITY).filled())))?;
        }
    }
    // Obstacles: one filled <rect> each, an outline, and the index at the centre; a map's
    // thousands of boxes as the pixels they cover instead (`covered_pixels`), unlabelled.
    let label = TextStyle::from((FONT, 20).into_font()).color(&OBSTACLE_EDGE).pos(Pos::new(HPos::Center, VPos::Center));
    let many = view.boxes.len() > MAP_SCALE_BOXES;
    if many {
        for (lo, hi) in covered_pixels(&view.boxes, [xr, yr], plot_dims) {
            chart.draw_series(std::iter::once(Rectangle::new([lo, hi], OBSTACLE_FILL.filled())))?;
        }
    }
    for (j, (min, max)) in view.boxes.iter().enumerate().filter(|_| !many) {
        let corners = [(min[0], min[1]), (max[0], max[1])];
        chart.draw_series(std::iter::once(Rectangle::new(corners, OBSTACLE_FILL.filled())))?;
        chart.draw_series(std::iter::once(Rectangle::new(corners, OBSTACLE_EDGE.stroke_width(1))))?;
        // At map scale (a map's boxes, a few pixels each) only the boxes the label fits in carry it.
        let text = format!("#{j}");
        let pixels = |a: usize, r: [f64; 2], size: u32| (max[a] - min[a]) / (r[1] - r[0]) * size as f64;
        if pixels(0, xr, plot_dims.0) >= 12.0 * text.len() as f64 && pixels(1, yr, plot_dims.1) >= 22.0 {
            let centre = (0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1]));
            chart.draw_series(std::iter::once(Text::new(text, centre, label.clone())))?;
        }
    }
    // The routes, behind the path: one faint polyline each.
    for route in view.routes.iter().flat_map(|r| &r.routes) {
        chart
            .draw_series(LineSeries::new(route.iter().copied(), ROUTE.mix(ROUTE_OPACITY).stroke_width(ROUTE_WIDTH)))?;
    }

    chart.draw_series(LineSeries::new(view.path.iter().copied(), PATH.stroke_width(2)))?;
    chart.draw_series(view.knots.iter().map(|&p| Circle::new(p, 3, KNOT.filled())))?;

    // Start and goal labels point away from the path: back from the first segment, onward
    // from the last one.
    let (start, goal) = (view.start, view.goal);
    let (first, before_last) = match view.knots.len() {
        0 | 1 => ((start.0 - 1.0, start.1), (goal.0 - 1.0, goal.1)),
        n => (view.knots[1], view.knots[n - 2]),
    };
    chart.draw_series(std::iter::once(TriangleMarker::new(start, 8, START.filled())))?;
    draw_label(&mut chart, start, (start.0 - first.0, start.1 - first.1), 12.0, &[LEGEND_START], &START)?;
    chart.draw_series(std::iter::once(Cross::new(goal, 7, GOAL.stroke_width(3))))?;
    draw_label(&mut chart, goal, (goal.0 - before_last.0, goal.1 - before_last.1), 12.0, &[LEGEND_GOAL], &GOAL)?;

    let tag_style = TextStyle::from((FONT, 14).into_font()).color(&WAYPOINT).pos(Pos::new(HPos::Left, VPos::Bottom));
    for (i, &w) in view.waypoints.iter().enumerate() {
        let mark = EmptyElement::at(w) + PathElement::new(diamond((0, 0)), WAYPOINT.stroke_width(2));
        chart.draw_series(std::iter::once(mark))?;
        chart.draw_series(std::iter::once(
            EmptyElement::at(w) + Text::new(format!("w{i}"), (8, -6), tag_style.clone()),
        ))?;
    }

    if let Some(c) = &view.closest {
        let (p, q) = (c.at, c.nearest);
        chart.draw_series(DashedLineSeries::new(vec![p, q], 4, 3, CLEARANCE.stroke_width(2)))?;
        chart.draw_series(std::iter::once(Circle::new(p, 7, CLEARANCE.stroke_width(2))))?;
        // The label goes outside the obstacle: from the path point away from the obstacle, or,
        // when the path is inside, from the nearest boundary point outwards.
        let (anchor, dir) = if c.distance >= 0.0 { (p, (p.0 - q.0, p.1 - q.1)) } else { (q, (q.0 - p.0, q.1 - p.1)) };
        let dir = if c.label_up { (0.0, 1.0) } else { dir };
        let first_line = format!("{LEGEND_CLEARANCE} {} m", short(c.distance));
        let second_line = format!("t = {} s, obstacle #{}", short(c.time), c.obstacle);
        draw_label(&mut chart, anchor, dir, 14.0, &[&first_line, &second_line], &CLEARANCE)?;
    }
    Ok(())
}

/// Line height of 18 px labels, in pixels.
const LABEL_LINE: i32 = 18;

/// A text block of `lines` placed at `at` + `offset` with anchor (h, v), shifted so that its
/// estimated box (about 6.8 px per character, [`LABEL_LINE`] per line) stays inside the pixel
/// rectangle `area`. Returns the offset from `at` of the first line's anchor when every line is
/// drawn with (h, top) anchoring, one [`LABEL_LINE`] below the other.
fn label_block(
    at: (i32, i32),
    offset: (i32, i32),
    (h, v): (HPos, VPos),
    lines: &[&str],
    area: &(std::ops::Range<i32>, std::ops::Range<i32>),
) -> (i32, i32) {
    let w = lines.iter().map(|l| (6.8 * l.chars().count() as f64) as i32).max().unwrap_or(0);
    let ht = LABEL_LINE * lines.len() as i32;
    let (x, y) = (at.0 + offset.0, at.1 + offset.1);
    let x0 = match h {
        HPos::Left => x,
        HPos::Center => x - w / 2,
        HPos::Right => x - w,
    };
    let y0 = match v {
        VPos::Top => y,
        VPos::Center => y - ht / 2,
        VPos::Bottom => y - ht,
    };
    let shift = |lo: i32, len: i32, range: &std::ops::Range<i32>| {
        if lo < range.start + 2 {
            range.start + 2 - lo
        } else if lo + len > range.end - 2 {
            (range.end - 2 - len - lo).max(range.start + 2 - lo)
        } else {
            0
        }
    };
    (offset.0 + shift(x0, w, &area.0), y0 - at.1 + shift(y0, ht, &area.1))
}

/// The margins and label areas of every panel's chart.
fn panel_chart<'a, 'b, DB: DrawingBackend>(area: &'a DrawingArea<DB, Shift>) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.margin_left(10).margin_right(32).margin_bottom(8).x_label_area_size(46).y_label_area_size(64);
    b
}

/// The grid and axis labels every panel shares.
fn draw_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_desc: &str,
    y_desc: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 19))
        .max_light_lines(1)
        .light_line_style(RGBColor(0xF0, 0xF0, 0xF0))
        .bold_line_style(RGBColor(0xD8, 0xD8, 0xD8))
        .draw()
}

/// Draws `lines` as a label block (see [`label_block`]) at data point `at`.
fn draw_label<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    at: (f64, f64),
    dir: (f64, f64),
    distance: f64,
    lines: &[&str],
    color: &'static RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (offset, h, v) = placement(dir, distance);
    let area = chart.plotting_area().get_pixel_range();
    let (dx, dy) = label_block(chart.backend_coord(&at), offset, (h, v), lines, &area);
    for (i, line) in lines.iter().enumerate() {
        let style = tag(color, h, VPos::Top);
        chart.draw_series(std::iter::once(
            EmptyElement::at(at) + Text::new(line.to_string(), (dx, dy + LABEL_LINE * i as i32), style),
        ))?;
    }
    Ok(())
}

/// Obstacles from which a view draws the pixels its boxes cover rather than each box.
pub const MAP_SCALE_BOXES: usize = 400;
/// Most rectangles [`covered_pixels`] returns: it coarsens its grid until they fit.
pub const MAX_MAP_RECTS: usize = 20_000;

/// The boxes as the plot's pixels they touch (a box thinner than a pixel still shows), merged
/// into rectangles (runs along x, then equal runs of consecutive rows): their number grows with
/// the picture's detail, not with the map's boxes. The grid coarsens by 2 until at most
/// [`MAX_MAP_RECTS`] remain.
fn covered_pixels(boxes: &[Footprint], [xr, yr]: [[f64; 2]; 2], (w, h): (u32, u32)) -> Vec<((f64, f64), (f64, f64))> {
    let mut scale = 1usize;
    loop {
        let (nx, ny) = ((w as usize).div_ceil(scale).max(1), (h as usize).div_ceil(scale).max(1));
        let (cw, ch) = ((xr[1] - xr[0]) / nx as f64, (yr[1] - yr[0]) / ny as f64);
        let mut grid = vec![false; nx * ny];
        let span = |lo: f64, hi: f64, origin: f64, size: f64, n: usize| {
            let a = ((lo - origin) / size).floor().clamp(0.0, n as f64) as usize;
            let b = ((hi - origin) / size).ceil().clamp(0.0, n as f64) as usize;
            (a, b.max(a + 1).min(n))
        };
        for (min, max) in boxes {
            if max[0] < xr[0] || min[0] > xr[1] || max[1] < yr[0] || min[1] > yr[1] {
                continue;
            }
            let (i0, i1) = span(min[0], max[0], xr[0], cw, nx);
            let (j0, j1) = span(min[1], max[1], yr[0], ch, ny);
            for j in j0..j1 {
                grid[j * nx + i0..j * nx + i1].fill(true);
            }
        }
        // Runs per row; a run equal to one open in the row below extends it upwards.
        let mut open: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
        let mut rects = Vec::new();
        let close = |(i0, i1): (usize, usize), j0: usize, j1: usize, rects: &mut Vec<_>| {
            let x = |i: usize| xr[0] + i as f64 * cw;
            let y = |j: usize| yr[0] + j as f64 * ch;
            rects.push(((x(i0), y(j0)), (x(i1), y(j1))));
        };
        for j in 0..=ny {
            let mut runs = Vec::new();
            if j < ny {
                let row = &grid[j * nx..(j + 1) * nx];
                let mut i = 0;
                while i < nx {
                    if row[i] {
                        let start = i;
                        while i < nx && row[i] {
                            i += 1;
                        }
                        runs.push((start, i));
                    }
                    i += 1;
                }
            }
            let mut next = std::collections::BTreeMap::new();
            for run in runs {
                next.insert(run, open.remove(&run).unwrap_or(j));
            }
            for (run, from) in std::mem::replace(&mut open, next) {
                close(run, from, j, &mut rects);
            }
        }
        if rects.len() <= MAX_MAP_RECTS || scale >= w.max(h) as usize {
            return rects;
        }
        scale *= 2;
    }
}

/// Where to put a label `distance` pixels from its point in the data-space direction `dir`
/// (equal aspect, so pixel directions are data directions with y flipped): the pixel offset and
/// the text anchor that keeps the text on that side. A zero direction means up and right.
fn placement(dir: (f64, f64), distance: f64) -> ((i32, i32), HPos, VPos) {
    let (dx, dy) = (dir.0, -dir.1);
    let n = dx.hypot(dy);
    let (ux, uy) = if n > 0.0 && n.is_finite() { (dx / n, dy / n) } else { (0.6, -0.8) };
    let offset = ((distance * ux).round() as i32, (distance * uy).round() as i32);
    let h = if ux > 0.3 {
        HPos::Left
    } else if ux < -0.3 {
        HPos::Right
    } else {
        HPos::Center
    };
    let v = if uy > 0.3 {
        VPos::Top
    } else if uy < -0.3 {
        VPos::Bottom
    } else {
        VPos::Center
    };
    (offset, h, v)
}

/// An 18 px label in `color` anchored at (h, v).
fn tag(color: &'static RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle::from((FONT, 18).into_font()).color(color).pos(Pos::new(h, v))
}

/// The controls panel: each axis's acceleration against time as a step function, with the
/// bounds ±max_accel dashed (one grey pair when every axis has the same bound).
fn draw_controls<DB: DrawingBackend, const D: usize>(
    area: &DrawingArea<DB, Shift>,
    problem: &Problem<D>,
    trajectory: &Trajectory,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const COLORS: [RGBColor; 3] = [AX, AY, AZ];
    const LABELS: [&str; 3] = [LEGEND_AX, LEGEND_AY, LEGEND_AZ];
    const NAMES: [&str; 3] = ["x", "y", "z"];
    let stages = trajectory.stages::<D>();
    let n = trajectory.steps;
    let horizon = trajectory.time(n).max(f64::MIN_POSITIVE);
    let bounds = problem.max_accel;
    let same_bounds = bounds.iter().all(|&b| b == bounds[0]);
    let mut legend: Vec<(Glyph, String)> = (0..D).map(|i| (Glyph::Line(COLORS[i], 2), LABELS[i].to_string())).collect();
    if same_bounds {
        legend.push((Glyph::Dashed(BOUND_BOTH), format!("±max_accel = {} m/s²", short(bounds[0]))));
    } else {
        for i in 0..D {
            legend.push((Glyph::Dashed(COLORS[i]), format!("±max_accel {} = {} m/s²", NAMES[i], short(bounds[i]))));
        }
    }
    draw_legend_row(area, LEGEND_ROW / 2 + 2, &legend)?;
    let chart_area = area.margin(LEGEND_ROW, 0, 0, 0);

    let widest = bounds.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let accel = |k: usize| if stages.order() == 2 { stages.control(k) } else { stages.link(k, 2) };
    let peak = (0..n).flat_map(accel).filter(|a| a.is_finite()).fold(widest, |m, a| m.max(a.abs()));
    let peak = if peak > 0.0 && peak.is_finite() { peak } else { 1.0 };
    let mut chart = panel_chart(&chart_area).build_cartesian_2d(0.0..horizon, -1.15 * peak..1.15 * peak)?;
    draw_mesh(&mut chart, "t [s]", "acceleration [m/s²]")?;

    let bound_lines: Vec<(f64, RGBColor)> =
        if same_bounds { vec![(bounds[0], BOUND_BOTH)] } else { (0..D).map(|i| (bounds[i], COLORS[i])).collect() };
    for (b, color) in bound_lines {
        for level in [b, -b] {
            chart.draw_series(DashedLineSeries::new(
                vec![(0.0, level), (horizon, level)],
                7,
                5,
                color.stroke_width(2),
            ))?;
        }
    }
    for (axis, color) in COLORS.iter().enumerate().take(D) {
        if stages.order() == 2 {
            let steps = (0..n).flat_map(|k| {
                let a = stages.control(k)[axis];
                [(trajectory.time(k), a), (trajectory.time(k + 1), a)]
            });
            chart.draw_series(LineSeries::new(steps, color.stroke_width(2)))?;
        } else {
            // Jerk or snap input: the state's continuous acceleration, 8 points a step.
            let curve = (0..n)
                .flat_map(|k| (0..8).map(move |i| (k, trajectory.interval(k) * i as f64 / 8.0)))
                .map(|(k, tau)| (trajectory.time(k) + tau, trajectory.link_at::<D>(k, 2, tau)[axis]))
                .chain(std::iter::once((trajectory.time(n), stages.link(n, 2)[axis])));
            chart.draw_series(LineSeries::new(curve, color.stroke_width(2)))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::Dynamics;
    use crate::model::trajectory::variable_count;

    /// A straight-ish trajectory from the seed start towards the goal, bang-bang controls.
    fn rollout(problem: &Problem) -> Trajectory {
        let dynamics = Dynamics::new(2, problem.dt);
        let mut z = Vec::with_capacity(variable_count::<2>(2, problem.steps));
        let mut x = problem.start;
        for k in 0..problem.steps {
            let s = if 2 * k < problem.steps { 1.0 } else { -1.0 };
            let u = [s * 3.0, s * 2.4];
            z.extend_from_slice(x.as_flattened());
            z.extend_from_slice(&u);
            x = dynamics.step(&x, &u);
        }
        z.extend_from_slice(x.as_flattened());
        Trajectory { steps: problem.steps, dt: problem.dt, z, intervals: Vec::new() }
    }

    fn problem_with_two_obstacles() -> Problem {
        let mut p = Problem::seed();
        p.obstacles.push(Rect { min: [7.0, 1.0], max: [8.0, 2.0] });
        p
    }

    #[test]
    fn svg_has_one_filled_rect_per_obstacle_and_the_legend() {
        let problem = problem_with_two_obstacles();
        let svg = render_svg(
            &problem,
            &rollout(&problem),
            closest_approach(&problem.obstacles, &rollout(&problem)),
            None,
            None,
        )
        .unwrap();
        assert!(svg.starts_with("<svg") || svg.contains("<svg"), "{}", &svg[..200.min(svg.len())]);
        assert!(svg.trim_end().ends_with("</svg>"));
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", OBSTACLE_FILL.0, OBSTACLE_FILL.1, OBSTACLE_FILL.2);
        let obstacle_rects = svg.lines().filter(|l| l.trim_start().starts_with("<rect") && l.contains(&fill)).count();
        assert_eq!(obstacle_rects, problem.obstacles.len(), "{svg}");
        for label in [
            LEGEND_PATH,
            LEGEND_KNOTS,
            LEGEND_START,
            LEGEND_GOAL,
            LEGEND_OBSTACLE,
            LEGEND_CLEARANCE,
            LEGEND_AX,
            LEGEND_AY,
            "±max_accel",
            "#0",
            "#1",
            "x [m]",
            "y [m]",
            "t [s]",
            "cost J = ",
        ] {
            assert!(svg.contains(label), "missing {label:?}");
        }
        // Text is native SVG text, balanced tags.
        assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
        assert!(svg.matches("<text").count() > 20);
    }

    #[test]
    fn different_bounds_get_one_legend_entry_per_axis_and_no_obstacles_no_clearance() {
        let mut problem = Problem::seed();
        problem.max_accel = [3.0, 2.5];
        problem.obstacles.clear();
        let svg = render_svg(
            &problem,
            &rollout(&problem),
            closest_approach(&problem.obstacles, &rollout(&problem)),
            None,
            None,
        )
        .unwrap();
        assert!(svg.contains("±max_accel x = 3.000") && svg.contains("±max_accel y = 2.500"));
        assert!(!svg.contains(LEGEND_CLEARANCE) && !svg.contains(LEGEND_OBSTACLE));
        assert!(!svg.contains("#E8A27C"));
    }

    #[test]
    fn closest_approach_is_the_exact_minimum_over_segments_and_obstacles() {
        let problem = problem_with_two_obstacles();
        let traj = rollout(&problem);
        let c = closest_approach(&problem.obstacles, &traj).unwrap();
        // Fine sampling can only find larger (or equal) distances, and gets close.
        let sampled = (0..traj.steps)
            .flat_map(|k| {
                let seg = traj.segment(k);
                (0..=2000).map(move |i| seg.position(seg.duration * i as f64 / 2000.0))
            })
            .flat_map(|p| problem.obstacles.iter().map(move |r| crate::model::clearance::signed_distance(p, r)))
            .fold(f64::INFINITY, f64::min);
        assert!(c.distance <= sampled + 1e-12 && sampled - c.distance < 1e-3, "{c:?} vs {sampled}");
        let p = traj.segment::<2>(c.segment).position(c.time - traj.time(c.segment));
        assert!(
            (p[0] - c.position[0]).abs() < 1e-9 && (p[1] - c.position[1]).abs() < 1e-9,
            "{p:?} vs {:?}",
            c.position
        );
        assert_eq!(closest_approach(&[], &traj), None);
    }

    #[test]
    fn path_points_start_and_end_at_the_knots() {
        let problem = Problem::seed();
        let traj = rollout(&problem);
        let pts = path_points::<2>(&traj, PATH_SAMPLES_PER_SEGMENT, [0, 1]);
        assert_eq!(pts.len(), traj.steps * PATH_SAMPLES_PER_SEGMENT + 1);
        for k in 0..=traj.steps {
            let p = traj.stages::<2>().position(k);
            let q = pts[k * PATH_SAMPLES_PER_SEGMENT];
            assert!((p[0] - q.0).abs() < 1e-12 && (p[1] - q.1).abs() < 1e-12, "knot {k}");
        }
    }

    #[test]
    fn equal_aspect_ranges_have_equal_scale_and_contain_the_data() {
        let bounds = [[0.0, 10.0], [-2.0, 3.0]];
        for dims in [(900, 600), (300, 900), (500, 500)] {
            let [x, y] = equal_aspect_ranges(bounds, dims);
            let sx = (x[1] - x[0]) / f64::from(dims.0);
            let sy = (y[1] - y[0]) / f64::from(dims.1);
            assert!((sx - sy).abs() < 1e-12 * sx, "{dims:?}");
            assert!(x[0] < 0.0 && x[1] > 10.0 && y[0] < -2.0 && y[1] > 3.0);
        }
    }

    #[test]
    fn mismatched_steps_are_an_error() {
        let problem = Problem::seed();
        let mut traj = rollout(&problem);
        traj.steps = 0;
        traj.z.truncate(4);
        assert!(matches!(render_svg(&problem, &traj, None, None, None), Err(PlotError::StepMismatch { .. })));
    }
}
