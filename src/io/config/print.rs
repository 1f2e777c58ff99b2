//! `--print-config`: the fully resolved problem written back as config TOML.

use std::path::Path;

use crate::io::crazyflie::ExportSettings;
use crate::io::overrides::printable;
use crate::model::kinematics::Input;
use crate::model::problem::{CostScale, Formulation, Problem, SolverSettings, Strategy, Weights};
use crate::solver::ipopt::OptionValue;

use super::Loaded;
use super::error::ConfigError;

/// The fully resolved problem as config TOML (`--print-config`): every key written out with its
/// effective value (defaults filled in, `--set`/`--init` applied, `initial_guess.from_csv` as an
/// absolute path), so that `parse` of the text gives back the same `Problem`. plan's own Ipopt
/// options are listed as comments in `[solver.ipopt]`, where uncommenting one pins it.
/// In 3D the same tables with three numbers to every vector.
pub fn to_toml<const D: usize>(loaded: &Loaded<D>, source: &Path) -> Result<String, ConfigError> {
    render(&Resolved::of(&loaded.problem), loaded.from_csv.as_deref(), source, Some(&loaded.export))
}

/// A stable hash of the resolved problem (16 hex digits of SHA-256): of the `--print-config`
/// text without its comments and without `from_csv`'s path, then the bits of the starting
/// trajectory that file gave. Two runs with the same hash solve the same problem, whatever the
/// config's file name, key order, comments, or the spelling of its numbers. The `[export]`
/// table is left out: it changes how a plan is written, not the problem solved.
pub fn problem_hash<const D: usize>(loaded: &Loaded<D>) -> String {
    use sha2::{Digest, Sha256};
    let text = render(&Resolved::of(&loaded.problem), None, Path::new(""), None)
        .expect("rendering without a path cannot fail");
    let mut hasher = Sha256::new();
    for line in text.lines().filter(|l| !l.trim_start().starts_with('#')) {
        hasher.update(line.as_bytes());
        hasher.update(b"\n");
    }
    if let Some(z) = &loaded.problem.initial_trajectory {
        hasher.update(b"initial_trajectory\n");
        for x in z {
            hasher.update(x.to_bits().to_le_bytes());
        }
    }
    hasher.finalize().iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// A waypoint's `position`, its `velocity` when given, and its resolved `step`.
type PrintedWaypoint<'a> = (&'a [f64], Option<&'a [f64]>, usize);

/// What a config says, of either dimension: the problem's every key, vectors as slices.
struct Resolved<'a> {
    /// 2 or 3: the length of every vector.
    dimension: usize,
    steps: usize,
    dt: f64,
    start: (&'a [f64], &'a [f64]),
    goal: (&'a [f64], &'a [f64]),
    goal_tolerances: (f64, f64),
    max_accel: &'a [f64],
    /// The optional `[limits]` keys: `max_velocity` (D numbers), `max_speed`, `max_accel_norm`.
    limits: (Option<&'a [f64]>, Option<f64>, Option<f64>),
    weights: &'a Weights,
    /// Each obstacle's `min` and `max`.
    obstacles: Vec<(&'a [f64], &'a [f64])>,
    alpha: f64,
    samples_per_step: usize,
    ensure_clearance: Option<f64>,
    guess_accel: &'a [f64],
    strategy: &'a Strategy,
    formulation: &'a Formulation,
    solver: &'a SolverSettings,
    /// Each waypoint's `position`, `velocity` when given, and its resolved `step`.
    waypoints: Vec<PrintedWaypoint<'a>>,
    goal_hard: bool,
    /// `vehicle.radius` and the `[workspace]` corners.
    vehicle_radius: f64,
    workspace: Option<(&'a [f64], &'a [f64])>,
    free_time: Option<crate::model::free_time::FreeTime>,
    normalize_penalty: bool,
    /// `model.input`, and the start's and goal's links after the velocity (its order's).
    input: Input,
    start_links: Vec<&'a [f64]>,
    goal_links: Vec<&'a [f64]>,
    max_jerk: Option<&'a [f64]>,
}

impl<'a> Resolved<'a> {
    /// The problem of either dimension, every field by name.
    fn of<const D: usize>(problem: &'a Problem<D>) -> Resolved<'a> {
        // Every field by name, so a new `Problem` field cannot be forgotten here.
        let Problem {
            steps,
            dt,
            input,
            start,
            goal,
            max_accel,
            limits,
            weights,
            obstacles,
            alpha,
            guess_accel,
            initial_trajectory: _, // written as `from_csv`, the file it was read from
            strategy,
            samples_per_step,
            ensure_clearance,
            goal_tolerance,
            goal_velocity_tolerance,
            formulation,
            solver,
            waypoints,
            goal_hard,
            vehicle_radius,
            workspace,
            free_time,
            normalize_penalty,
        } = problem;
        Resolved {
            dimension: D,
            steps: *steps,
            dt: *dt,
            start: (&start[0], &start[1]),
            goal: (&goal[0], &goal[1]),
            goal_tolerances: (*goal_tolerance, *goal_velocity_tolerance),
            max_accel,
            limits: (limits.max_velocity.as_ref().map(|v| &v[..]), limits.max_speed, limits.max_accel_norm),
            weights,
            obstacles: obstacles.iter().map(|o| (&o.min[..], &o.max[..])).collect(),
            alpha: *alpha,
            samples_per_step: *samples_per_step,
            ensure_clearance: *ensure_clearance,
            guess_accel,
            strategy,
            formulation,
            solver,
            waypoints: waypoints
                .iter()
                .map(|w| (&w.position[..], w.velocity.as_ref().map(|v| &v[..]), w.step))
                .collect(),
            goal_hard: *goal_hard,
            vehicle_radius: *vehicle_radius,
            workspace: workspace.as_ref().map(|w| (&w.min[..], &w.max[..])),
            free_time: *free_time,
            normalize_penalty: *normalize_penalty,
            input: *input,
            start_links: start.links()[2..].iter().map(|l| &l[..]).collect(),
            goal_links: goal.links()[2..].iter().map(|l| &l[..]).collect(),
            max_jerk: limits.max_jerk.as_ref().map(|j| &j[..]),
        }
    }
}

/// `acceleration = …` (and `jerk = …`) of a start or goal of a jerk or snap model.
fn higher_links(links: &[&[f64]]) -> String {
    links.iter().zip(["acceleration", "jerk"]).map(|(l, key)| format!("\n{key} = {}", vector(l))).collect()
}

/// The problem as config TOML, `from_csv` naming this file, with the `[export]` table when given.
fn render(
    r: &Resolved<'_>,
    from_csv: Option<&Path>,
    source: &Path,
    export: Option<&ExportSettings>,
) -> Result<String, ConfigError> {
    let Weights { control, smoothness, terminal, obstacle, scale } = r.weights;
    let mut t = String::new();
    let mut line = |text: String| push_line(&mut t, text);
    line(format!("# plan --print-config of {}:", printable(&source.display().to_string())));
    line("# the fully resolved problem, every default filled in, --set and --init applied;".into());
    line("# plan --config with this file solves the same problem.".into());
    line(String::new());
    // The free-time keys only when set, so that a config without them keeps its problem_hash.
    let free_time = r.free_time.map_or(String::new(), |f| {
        let max = if f.max_duration.is_finite() {
            format!("\nmax_duration = {}", num(f.max_duration))
        } else {
            String::new()
        };
        format!("free_time = true\nmin_duration = {}{max}\n", num(f.min_duration))
    });
    line(format!("[horizon]\nsteps = {}\ndt = {}\n{free_time}", r.steps, num(r.dt)));
    // Written only for jerk and snap input, so that an acceleration config keeps its problem_hash.
    if r.input != Input::Acceleration {
        line(format!("[model]\ninput = {}\n", quoted(r.input.name())));
    }
    line(format!(
        "[start]\nposition = {}\nvelocity = {}{}\n",
        vector(r.start.0),
        vector(r.start.1),
        higher_links(&r.start_links)
    ));
    line(format!(
        "[goal]\nposition = {}\nvelocity = {}{}\ntolerance = {}\nvelocity_tolerance = {}{}\n",
        vector(r.goal.0),
        vector(r.goal.1),
        higher_links(&r.goal_links),
        num(r.goal_tolerances.0),
        num(r.goal_tolerances.1),
        if r.goal_hard { "\nhard = true" } else { "" }
    ));
    line(format!("[limits]\nmax_accel = {}", vector(r.max_accel)));
    if let Some(j) = r.max_jerk {
        line(format!("max_jerk = {}", vector(j)));
    }
    limit_lines(&mut line, r.limits);
    let scale = match scale {
        CostScale::PerStep => "per-step",
        CostScale::PerSecond => "per-second",
    };
    let time = r.free_time.map_or(String::new(), |f| format!("time = {}\n", num(f.weight)));
    line(format!(
        "[weights]\ncontrol = {}\nsmoothness = {}\nterminal = {}\nobstacle = {}\nscale = {}\n{time}",
        num(*control),
        num(*smoothness),
        num(*terminal),
        num(*obstacle),
        quoted(scale)
    ));
    if r.obstacles.is_empty() {
        line("# no obstacles\n".into());
    }
    // Written in place (a map's 10⁵ boxes): the text `vector` would give, without its strings.
    for (min, max) in &r.obstacles {
        t.push_str("[[obstacles]]\nmin = ");
        write_vector(&mut t, min);
        t.push_str("\nmax = ");
        write_vector(&mut t, max);
        t.push_str("\n\n");
    }
    let mut line = |text: String| push_line(&mut t, text);
    for (position, velocity, step) in &r.waypoints {
        let velocity = velocity.map_or(String::new(), |v| format!("velocity = {}\n", vector(v)));
        line(format!("[[waypoints]]\nposition = {}\n{velocity}step = {step}\n", vector(position)));
    }
    line(format!("[penalty]\nalpha = {}\nsamples_per_step = {}", num(r.alpha), r.samples_per_step));
    let ensure = match r.ensure_clearance {
        Some(m) => format!("ensure_clearance = {}\n", num(m)),
        None => "# ensure_clearance: not set (no refinement)\n".into(),
    };
    // Written only when on, so that a config without it keeps its problem_hash.
    let normalize =
        if r.normalize_penalty { "normalize = true" } else { "# normalize: false (each box's plain penalty)" };
    line(format!("{ensure}{normalize}\n"));
    // Written only when set, so that a config without them keeps its problem_hash.
    line(match r.vehicle_radius {
        0.0 => "# [vehicle] radius: 0 (a point: every clearance is the centre's)\n".into(),
        radius => format!("[vehicle]\nradius = {}\n", num(radius)),
    });
    line(match r.workspace {
        Some((min, max)) => format!("[workspace]\nmin = {}\nmax = {}\n", vector(min), vector(max)),
        None => "# [workspace]: not set (no walls, no floor)\n".into(),
    });
    initial_guess_table(&mut t, r.guess_accel, r.strategy, from_csv)?;
    if let Some(export) = export {
        export_table(&mut t, export, r.dimension);
    }
    solver_tables(&mut t, r.formulation, r.solver);
    Ok(t)
}

/// `[export]`: how `--export-crazyflie` flies the plan (a 3D plan flies its own z: no altitude).
fn export_table(t: &mut String, export: &ExportSettings, dimension: usize) {
    let ExportSettings { altitude, yaw, max_pieces } = export;
    push_line(t, "[export]".into());
    push_line(
        t,
        match altitude {
            Some(a) => format!("altitude = {}", num(*a)),
            None if dimension < 3 => "# altitude: not set (--export-crazyflie needs it for a 2D plan)".into(),
            None => "# altitude: not set (a 3D plan flies its own z; a 3D config may not set it)".into(),
        },
    );
    push_line(t, format!("yaw = {}\nmax_pieces = {max_pieces}\n", num(*yaw)));
}

/// The optional `[limits]` keys, each written or noted as not set, then the table's blank line.
fn limit_lines(line: &mut impl FnMut(String), limits: (Option<&[f64]>, Option<f64>, Option<f64>)) {
    let (max_velocity, max_speed, max_accel_norm) = limits;
    line(match max_velocity {
        Some(v) => format!("max_velocity = [{}]", v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", ")),
        None => "# max_velocity: not set (no per-axis velocity bound)".into(),
    });
    line(match max_speed {
        Some(s) => format!("max_speed = {}", num(s)),
        None => "# max_speed: not set (no speed bound)".into(),
    });
    line(match max_accel_norm {
        Some(a) => format!("max_accel_norm = {}\n", num(a)),
        None => "# max_accel_norm: not set (no acceleration-norm bound)\n".into(),
    });
}

/// `[initial_guess]`: the bang-bang acceleration, the strategy, and `from_csv` as the absolute
/// path that was read (refused when it is not UTF-8, which TOML cannot hold).
fn initial_guess_table(
    t: &mut String,
    guess_accel: &[f64],
    strategy: &Strategy,
    from_csv: Option<&Path>,
) -> Result<(), ConfigError> {
    let (name, routes) = match strategy {
        Strategy::BangBang => ("bang-bang", String::new()),
        Strategy::MultiStart => ("multi-start", String::new()),
        Strategy::Global { routes } => ("global", format!("\nroutes = {routes}")),
    };
    push_line(t, format!("[initial_guess]\naccel = {}\nstrategy = {}{routes}", vector(guess_accel), quoted(name)));
    push_line(
        t,
        match from_csv {
            Some(path) => {
                let text = path.to_str().ok_or_else(|| ConfigError::NotPrintable { path: path.to_path_buf() })?;
                format!("from_csv = {}\n", quoted(text))
            }
            None => "# from_csv: not set (the bang-bang guess)\n".into(),
        },
    );
    Ok(())
}

/// `[solver]` and `[solver.ipopt]`.
fn solver_tables(t: &mut String, formulation: &Formulation, solver: &SolverSettings) {
    let SolverSettings { max_iter, tol, print_level, ipopt } = solver;
    let formulation = match formulation {
        Formulation::MultipleShooting => "multiple-shooting",
        Formulation::SingleShooting => "single-shooting",
    };
    push_line(
        t,
        format!(
            "[solver]\nmax_iter = {max_iter}\ntol = {}\nprint_level = {print_level}\nformulation = {}\n",
            num(*tol),
            quoted(formulation)
        ),
    );
    ipopt_table(t, ipopt);
}

/// `[solver.ipopt]`: plan's own defaults as comments (marked where the table overrides them),
/// then the table's options.
fn ipopt_table(t: &mut String, ipopt: &[(String, OptionValue)]) {
    push_line(t, "[solver.ipopt]".into());
    push_line(t, "# Ipopt options plan sets, in this order: tol, max_iter and print_level from [solver]".into());
    push_line(t, "# (print_level 0 under -q; 5 under -v when it is 0), then these defaults, then this".into());
    push_line(t, "# table (later settings win; uncomment a default to pin it):".into());
    for (name, value) in crate::solver::options::DEFAULT_IPOPT_OPTIONS {
        if ipopt.iter().any(|(n, _)| n == name) {
            push_line(t, format!("# ({name}: plan's default {value}, set below)"));
        } else {
            push_line(t, format!("# {name} = {value}"));
        }
    }
    push_line(t, "# and always sb = \"yes\" and option_file_name = \"\" (no ipopt.opt file is read).".into());
    for (name, value) in ipopt {
        let value = match value {
            OptionValue::Str(s) => quoted(s),
            OptionValue::Int(i) => i.to_string(),
            OptionValue::Num(x) => num(*x),
        };
        push_line(t, format!("{name} = {value}"));
    }
}

fn push_line(t: &mut String, text: String) {
    t.push_str(&text);
    t.push('\n');
}

fn num(x: f64) -> String {
    crate::io::output::format_float(x)
}

/// [`vector`]'s text appended to `t`.
fn write_vector(t: &mut String, v: &[f64]) {
    t.push('[');
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            t.push_str(", ");
        }
        write_debug_float(t, *x);
    }
    t.push(']');
}

/// `{x:?}` appended to `t`, with a fast path for the coordinates of a map (a few decimals):
/// for 10⁻⁴ ≤ |x| < 2³² (where `{:?}` writes no exponent) and x = m / 10⁶ exactly for an
/// integer m, the digits of m with the trailing zeros of its six decimals dropped (one kept).
/// That is `{:?}`'s text: it writes the shortest decimal that reads back as x, and below 2³² an
/// ulp is under 10⁻⁶, so no other decimal of at most six places reads back as x.
fn write_debug_float(t: &mut String, x: f64) {
    use std::fmt::Write;
    let a = x.abs();
    let m = (a * 1e6).round();
    if (1e-4..4_294_967_296.0).contains(&a) && m / 1e6 == a {
        let m = m as u64;
        let (int, mut frac, mut places) = (m / 1_000_000, m % 1_000_000, 6);
        while places > 1 && frac % 10 == 0 {
            frac /= 10;
            places -= 1;
        }
        // The digits written by hand: `write!` costs more than the rest of the hash per box.
        let mut digits = [0u8; 32];
        let mut at = digits.len();
        let put = |digits: &mut [u8; 32], at: &mut usize, mut n: u64, mut width: usize| {
            while n > 0 || width > 0 {
                *at -= 1;
                digits[*at] = b'0' + (n % 10) as u8;
                n /= 10;
                width = width.saturating_sub(1);
            }
        };
        put(&mut digits, &mut at, frac, places);
        at -= 1;
        digits[at] = b'.';
        put(&mut digits, &mut at, int, 1);
        if x < 0.0 {
            at -= 1;
            digits[at] = b'-';
        }
        t.push_str(std::str::from_utf8(&digits[at..]).expect("ASCII digits"));
    } else {
        write!(t, "{x:?}").expect("writing to a String cannot fail");
    }
}

/// `[1.0, 2.5]`, `[1.0, 2.5, -3.0]`.
fn vector(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", "))
}

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::config::parse;
    use crate::io::overrides::Override;

    const SEED: &str = include_str!("../../../configs/default.toml");

    fn loaded(sets: &[&str]) -> Loaded {
        let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
        parse(Path::new("configs/default.toml"), SEED, &overrides).unwrap()
    }

    /// `to_toml` then `parse` gives back an equal `Problem`, for every key set away from its default.
    #[test]
    fn printed_config_parses_to_the_same_problem() {
        let variants: [&[&str]; 6] = [
            &[],
            &[
                "horizon.dt=0.1",
                "start.velocity=[0.5,-1e-9]",
                "goal.velocity=[1,2]",
                "goal.tolerance=1e-300",
                "goal.velocity_tolerance=0.3",
                "limits.max_accel=[2.5,1e200]",
                "weights.smoothness=0",
                "weights.scale=per-second",
                "export.altitude=1.25",
                "export.yaw=-0.5",
                "export.max_pieces=100",
                "penalty.alpha=7.25",
                "penalty.samples_per_step=3",
                "penalty.ensure_clearance=0.05",
                "initial_guess.accel=[-1,0.1]",
                "initial_guess.strategy=multi-start",
                "penalty.ensure_clearance=0.05",
                "solver.max_iter=0",
                "solver.tol=3e-7",
                "solver.print_level=12",
                "solver.formulation=single-shooting",
            ],
            &["limits.max_velocity=[2.5,1e-3]", "limits.max_speed=3.25", "limits.max_accel_norm=1e200"],
            &["limits.max_velocity=4"],
            &[
                "obstacles=[]",
                "solver.ipopt.mu_strategy=\"adaptive\"",
                "solver.ipopt.mumps_scaling=2",
                "solver.ipopt.bound_push=1.0",
            ],
            &["obstacles=[{min=[0,0],max=[1,1]},{min=[-3,2],max=[5,2.5]}]", "solver.ipopt.warm_start_init_point=false"],
        ];
        for sets in variants {
            let original = loaded(sets);
            let text = to_toml(&original, Path::new("configs/default.toml")).unwrap();
            let again =
                parse(Path::new("printed.toml"), &text, &[]).unwrap_or_else(|e| panic!("{sets:?}: {e}\n{text}"));
            assert_eq!(again.problem, original.problem, "{sets:?}\n{text}");
            assert_eq!(again.export, original.export, "{sets:?}\n{text}");
            assert_eq!(to_toml(&again, Path::new("configs/default.toml")).unwrap(), text, "{sets:?}: not idempotent");
        }
    }

    /// A 3D config printed and loaded again is the same problem, strategy, tolerances and export,
    /// and prints the same text again.
    #[test]
    fn a_printed_3d_config_loads_to_the_same_problem() {
        const PILLAR: &str = include_str!("../../../configs/pillar_3d.toml");
        let spatial = |text: &str, sets: &[&str]| {
            let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
            match crate::io::config::parse_any_in(Path::new("p.toml"), Path::new(""), text, &overrides).unwrap() {
                crate::io::config::Validated::Space(s) => s,
                crate::io::config::Validated::Plane(_) => panic!("not 3D"),
            }
        };
        for sets in [
            &[][..],
            &[
                "goal.tolerance=1e-3",
                "goal.velocity_tolerance=0.25",
                "weights.scale=per-second",
                "initial_guess.strategy=multi-start",
                "export.yaw=-0.5",
                "export.max_pieces=64",
                "obstacles=[]",
                "solver.ipopt.mu_strategy=\"adaptive\"",
            ],
            &["obstacles=[{min=[0,0,0],max=[1,1,1]},{min=[-3,2,1e-3],max=[5,2.5,0.5]}]", "horizon.dt=0.1"],
        ] {
            let original = spatial(PILLAR, sets);
            let text = to_toml(&original, Path::new("configs/pillar_3d.toml")).unwrap();
            let again = spatial(&text, &[]);
            assert_eq!(again.problem, original.problem, "{sets:?}\n{text}");
            assert_eq!(again.export, original.export, "{sets:?}");
            assert_eq!(to_toml(&again, Path::new("configs/pillar_3d.toml")).unwrap(), text, "{sets:?}");
            assert!(text.contains("\nposition = [0.0, 0.0, 1.0]\n") && !text.contains("\naltitude"), "{text}");
        }
    }

    #[test]
    fn the_export_table_is_printed_but_not_hashed() {
        let plain = loaded(&[]);
        let text = to_toml(&plain, Path::new("c")).unwrap();
        assert!(text.contains("\nscale = \"per-step\"\n"), "{text}");
        assert!(
            text.contains("\n[export]\n# altitude: not set (--export-crazyflie needs it for a 2D plan)\nyaw = 0.0\nmax_pieces = 31\n\n[solver]\n"),
            "{text}"
        );
        let flown = loaded(&["export.altitude=1", "export.yaw=0.5", "export.max_pieces=40"]);
        assert!(
            to_toml(&flown, Path::new("c"))
                .unwrap()
                .contains("\n[export]\naltitude = 1.0\nyaw = 0.5\nmax_pieces = 40\n")
        );
        assert_eq!(problem_hash(&flown), problem_hash(&plain));
        assert_ne!(problem_hash(&loaded(&["weights.scale=per-second"])), problem_hash(&plain));
    }

    #[test]
    fn a_default_the_ipopt_table_sets_is_marked_and_the_value_written_below() {
        let text = to_toml(
            &loaded(&["solver.ipopt.mumps_scaling=8", "solver.ipopt.mu_strategy=\"adaptive\""]),
            Path::new("c"),
        )
        .unwrap();
        let table = &text[text.find("[solver.ipopt]\n").unwrap()..];
        assert!(table.contains("\n# (mumps_scaling: plan's default 0, set below)\n"), "{table}");
        assert!(table.contains("\n# mumps_pivot_order = 2\n"), "{table}");
        assert!(table.ends_with("\nmu_strategy = \"adaptive\"\nmumps_scaling = 8\n"), "{table}");
    }

    #[test]
    fn a_from_csv_path_toml_cannot_hold_is_refused() {
        use std::os::unix::ffi::OsStrExt;
        let mut printed = loaded(&[]);
        let path = std::path::PathBuf::from(std::ffi::OsStr::from_bytes(b"/tmp/guess\xff.csv"));
        printed.from_csv = Some(path.clone());
        assert!(matches!(to_toml(&printed, Path::new("c")), Err(ConfigError::NotPrintable { path: p }) if p == path));
        printed.from_csv = Some("/tmp/guess \"1\".csv".into());
        assert!(to_toml(&printed, Path::new("c")).unwrap().contains("\nfrom_csv = '/tmp/guess \"1\".csv'\n"));
    }

    #[test]
    fn the_fast_float_text_is_debugs() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut values = vec![
            0.0,
            -0.0,
            1e-4,
            0.0001,
            0.00015,
            1e-5,
            4294967295.5,
            4294967296.0,
            100.0,
            100.5,
            -2.25,
            0.1,
            1.0 / 3.0,
        ];
        for _ in 0..300_000 {
            let r = next();
            let places = (r % 8) as i32;
            let m = (next() >> (r % 40 + 11)) as f64;
            let x = m / 10f64.powi(places);
            values.push(if r >> 63 == 1 { -x } else { x });
            values.push(f64::from_bits(next()));
        }
        for x in values {
            let mut t = String::new();
            write_debug_float(&mut t, x);
            assert_eq!(t, format!("{x:?}"), "{x:e}");
        }
    }
}
