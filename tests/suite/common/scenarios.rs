//! The scenario configs the integration tests share, as TOML text or repository paths: the
//! shipped configs, the seed with text edits, the committed scenes of tests/fixtures/global/
//! (corridor, trap, slalom, ring) and the generated touch.
#![allow(dead_code)] // each test crate uses its own subset

use super::harness::repo_file;

/// The path of a shipped config, `configs/NAME.toml`, as a string for argument lists.
pub fn config(name: &str) -> String {
    repo_file(&format!("configs/{name}.toml")).to_str().expect("UTF-8 path").to_string()
}

/// The seed config `configs/default.toml`.
pub fn seed_config() -> String {
    config("default")
}

/// The text of the seed config.
pub fn seed_text() -> String {
    std::fs::read_to_string(seed_config()).expect("configs/default.toml is readable")
}

/// Byte offsets where `needle` occurs outside `#` comment lines (the seed config's header
/// comment repeats values such as `dt = 0.25`).
pub fn occurrences(text: &str, needle: &str) -> Vec<usize> {
    text.match_indices(needle)
        .map(|(offset, _)| offset)
        .filter(|&offset| {
            let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
            !text[line_start..].trim_start().starts_with('#')
        })
        .collect()
}

/// The one place `needle` occurs outside comments; panics (failing the test) otherwise.
pub fn find(text: &str, needle: &str) -> usize {
    let found = occurrences(text, needle);
    assert_eq!(
        found.len(),
        1,
        "`{needle}` occurs {} times outside comments; it must occur once in:\n{text}",
        found.len()
    );
    found[0]
}

/// The seed config with each `(from, to)` applied; every `from` must occur exactly once
/// (outside comments), so a change to the seed fails loudly instead of testing nothing.
pub fn seed_with(edits: &[(&str, &str)]) -> String {
    let mut text = seed_text();
    for &(from, to) in edits {
        let offset = find(&text, from);
        text.replace_range(offset..offset + from.len(), to);
    }
    text
}

/// 1-based (line, column) of a byte offset, the way plan reports TOML locations.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
    (line, column)
}

/// N = 40, dt = 0.25 from rest at (0, 0) to rest at `goal` between `obstacles`, with the seed's
/// weights, max_accel = 3 and alpha = 10.
pub fn scenario(goal: [f64; 2], obstacles: &[([f64; 2], [f64; 2])]) -> String {
    let mut toml = format!(
        "[horizon]\nsteps = 40\ndt = 0.25\n[start]\nposition = [0.0, 0.0]\n[goal]\nposition = [{:?}, {:?}]\n\
         [limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [penalty]\nalpha = 10.0\n",
        goal[0], goal[1]
    );
    for (min, max) in obstacles {
        toml.push_str(&format!(
            "[[obstacles]]\nmin = [{:?}, {:?}]\nmax = [{:?}, {:?}]\n",
            min[0], min[1], max[0], max[1]
        ));
    }
    toml
}

/// The text of a committed scene, `tests/fixtures/global/NAME.toml`: the one definition that
/// the tests, `bench/casadi_ref.py`'s references (tests/reference/README.md) and the README share.
pub fn fixture(name: &str) -> String {
    let path = repo_file(&format!("tests/fixtures/global/{name}.toml"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The path of a committed scene, `tests/fixtures/global/NAME.toml`, for argument lists.
pub fn fixture_path(name: &str) -> String {
    repo_file(&format!("tests/fixtures/global/{name}.toml")).to_str().expect("UTF-8 path").to_string()
}

/// The `corridor` scenario a user reported: a 6 m corridor between two walls with three 1 m
/// posts to slalom around; the seed formulation flies through the middle post between knots.
pub fn corridor() -> String {
    fixture("corridor")
}

/// The `trap` scenario: the goal inside a U that opens away from the start.
pub fn trap() -> String {
    fixture("trap")
}

/// The user's `touch` scenario: two 2 x 4 m boxes sharing the edge y = 0, across the straight
/// line from (0, 0) to (20, 0). `lower_top` is the lower box's top (0: touching, 0.4: overlap).
pub fn touch(lower_top: f64) -> String {
    scenario([20.0, 0.0], &[([9.0, -4.0], [11.0, lower_top]), ([9.0, 0.0], [11.0, 4.0])])
}

/// A slalom of four gates alternating between two walls 6 m apart (N = 48): posts 0.6 m wide
/// from the lower wall at x = 4 and 12, from the upper wall at x = 8 and 16, each leaving a 2 m gate.
pub fn slalom() -> String {
    fixture("slalom")
}

/// The start walled in by a ring of four boxes (1 m thick) with four 0.6 m gaps at the corners;
/// the goal 10 m away: connected for margins below 0.3 m, closed above.
pub fn ring() -> String {
    fixture("ring")
}

/// `--set`s that loosen Ipopt's tolerances until the seed's bang-bang guess counts as optimal,
/// so a run "converges" at its start: how the tests get a converged result beyond a hard limit.
pub const CONVERGE_AT_THE_START: [&str; 8] = [
    "--set",
    "solver.tol=1e3",
    "--set",
    "solver.ipopt.constr_viol_tol=1e3",
    "--set",
    "solver.ipopt.dual_inf_tol=1e9",
    "--set",
    "solver.ipopt.compl_inf_tol=1e9",
];

/// `text` without its `[workspace]` table (the lines from its header to the next table's): a
/// shipped 3D config as a problem with no room, for tests whose oracle or comparison is about
/// something else.
pub fn without_room(text: &str) -> String {
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        let header = line.trim_start().starts_with('[');
        if header {
            skipping = line.trim() == "[workspace]";
        }
        if !skipping {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// A 2D lab scene with jerk input, one box beside the straight line, every box limit and a room;
/// the velocity limit is active (the chain tests: chain_models, chain_single_shooting,
/// chain_norm_limits).
pub const CHAIN_LAB: &str = r#"
[model]
input = "jerk"

[horizon]
steps = 30
dt = 0.25

[start]
position = [0.0, 0.0]

[goal]
position = [6.0, 3.0]

[limits]
max_accel = 0.9
max_velocity = [1.6, 1.6]
max_jerk = 1.5

[weights]
control = 0.1
smoothness = 0.5
terminal = 600.0
obstacle = 500.0

[[obstacles]]
min = [2.4, 0.6]
max = [3.4, 1.6]

[workspace]
min = [-0.5, -0.5]
max = [6.5, 3.4]
"#;
