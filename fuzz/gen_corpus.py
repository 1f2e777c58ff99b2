#!/usr/bin/env python3
"""Writes the hand-made seed corpus of the `config` fuzz target into fuzz/corpus/config/.

Input format (see fuzz/check.rs): config text, then each `--set` argument after a 0xFF byte.
Run from anywhere: `python3 fuzz/gen_corpus.py`. The files are committed; rerunning rewrites
the crafted ones (named NN-*.in) and the copies of configs/*.toml (config-*.toml.in).
"""
import pathlib

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "corpus" / "config"
SEP = b"\xff"

BASE = """[horizon]
steps = 20
dt = 0.25
[start]
position = [0.0, 0.0]
[goal]
position = [10.0, 8.0]
[limits]
max_accel = 3.0
[weights]
control = 0.1
smoothness = 0.5
terminal = 600.0
obstacle = 500.0
[[obstacles]]
min = [3.5, 2.5]
max = [6.2, 5.5]
"""

BASE3D = """[horizon]
steps = 20
dt = 0.25
[start]
position = [0.0, 0.0, 1.0]
[goal]
position = [10.0, 8.0, 2.0]
[limits]
max_accel = 3.0
[weights]
control = 0.1
smoothness = 0.5
terminal = 600.0
obstacle = 500.0
[[obstacles]]
min = [3.5, 2.5, 0.0]
max = [6.2, 5.5, 3.0]
"""

def base_with(old, new):
    assert old in BASE, old
    return BASE.replace(old, new, 1)

# Overrides that build a whole valid config from an empty file.
FROM_NOTHING = [
    "horizon.steps=20", "horizon.dt=0.25", "start.position=[0,0]", "goal.position=[10,8]",
    "limits.max_accel=3", "weights.control=0.1", "weights.smoothness=0.5",
    "weights.terminal=600", "weights.obstacle=500",
]

CASES = [
    ("valid-base", BASE, []),
    ("valid-no-obstacles", BASE.split("[[obstacles]]")[0], []),
    ("valid-everything", BASE + """[penalty]
alpha = 25
[initial_guess]
accel = [0.5, -0.5]
[solver]
max_iter = 50
tol = 1e-6
print_level = 0
[solver.ipopt]
mu_strategy = "adaptive"
hessian_approximation = "limited-memory"
bound_push = 0.01
max_soc = 2
warm_start_init_point = false
""", []),
    ("valid-integers", base_with("dt = 0.25", "dt = 1").replace("max_accel = 3.0", "max_accel = [3, 2]"), []),
    ("valid-toml-number-forms", base_with("steps = 20", "steps = 0x14").replace("terminal = 600.0", "terminal = 6_00.0e0").replace("control = 0.1", "control = +0.0"), []),
    ("valid-denormal-dt", base_with("dt = 0.25", "dt = 5e-324"), []),
    ("valid-max-steps", base_with("steps = 20", "steps = 100000").split("[[obstacles]]")[0], []),
    ("valid-start-inside-obstacle", base_with("position = [0.0, 0.0]", "position = [4.0, 3.0]"), []),
    ("valid-crlf-bom", "\ufeff" + BASE.replace("\n", "\r\n"), []),
    ("valid-comments-tabs", "# comment\n" + BASE.replace(" = ", "\t=\t") + "# end", []),
    ("valid-dotted-keys", "horizon.steps = 20\nhorizon.dt = 0.25\nstart.position = [0, 0]\ngoal = { position = [1, 2], velocity = [0, 0] }\nlimits.max_accel = 1\nweights = { control = 0, smoothness = 0, terminal = 0, obstacle = 0 }\nobstacles = [{ min = [0, 0], max = [1, 1] }]\n", []),
    ("nan-dt", base_with("dt = 0.25", "dt = nan"), []),
    ("inf-weight", base_with("control = 0.1", "control = inf"), []),
    ("neg-inf-position", base_with("position = [10.0, 8.0]", "position = [-inf, 8.0]"), []),
    ("overflow-float", base_with("dt = 0.25", "dt = 1e309"), []),
    ("huge-steps", base_with("steps = 20", "steps = 1000000000"), []),
    ("i64-max-steps", base_with("steps = 20", "steps = 9223372036854775807"), []),
    ("i64-overflow-steps", base_with("steps = 20", "steps = 9223372036854775808"), []),
    ("zero-steps", base_with("steps = 20", "steps = 0"), []),
    ("negative-steps", base_with("steps = 20", "steps = -1"), []),
    ("float-steps", base_with("steps = 20", "steps = 20.0"), []),
    ("negative-weight", base_with("smoothness = 0.5", "smoothness = -0.5"), []),
    ("negative-zero-weight", base_with("smoothness = 0.5", "smoothness = -0.0"), []),
    ("zero-dt", base_with("dt = 0.25", "dt = 0"), []),
    ("string-steps", base_with("steps = 20", 'steps = "20"'), []),
    ("string-position", base_with("position = [0.0, 0.0]", 'position = "origin"'), []),
    ("mixed-max-accel", base_with("max_accel = 3.0", 'max_accel = [1, "x"]'), []),
    ("bool-max-accel", base_with("max_accel = 3.0", "max_accel = true"), []),
    ("three-max-accel", base_with("max_accel = 3.0", "max_accel = [1, 2, 3]"), []),
    ("empty-max-accel", base_with("max_accel = 3.0", "max_accel = []"), []),
    ("table-max-accel", base_with("max_accel = 3.0", "max_accel = { x = 1, y = 2 }"), []),
    ("date-dt", base_with("dt = 0.25", "dt = 1979-05-27T07:32:00Z"), []),
    ("position-three", base_with("position = [0.0, 0.0]", "position = [0.0, 0.0, 0.0]"), []),
    ("long-array", base_with("position = [0.0, 0.0]", "position = [" + ", ".join(["1.5"] * 600) + "]"), []),
    ("nested-array-position", base_with("position = [0.0, 0.0]", "position = [[0.0], [0.0]]"), []),
    ("obstacle-min-eq-max", base_with("max = [6.2, 5.5]", "max = [3.5, 5.5]"), []),
    ("obstacle-min-gt-max", base_with("max = [6.2, 5.5]", "max = [6.2, -5.5]"), []),
    ("obstacle-nan", base_with("min = [3.5, 2.5]", "min = [nan, 2.5]"), []),
    ("obstacle-unknown-key", base_with("max = [6.2, 5.5]", "max = [6.2, 5.5]\ncolor = \"red\""), []),
    ("obstacles-not-array", BASE.split("[[obstacles]]")[0] + "obstacles = 5\n", []),
    ("alpha-zero", BASE + "[penalty]\nalpha = 0\n", []),
    ("alpha-negative-inf", BASE + "[penalty]\nalpha = -inf\n", []),
    ("tol-zero-print-level-13", BASE + "[solver]\ntol = 0.0\nprint_level = 13\n", []),
    ("max-iter-negative", BASE + "[solver]\nmax_iter = -1\n", []),
    ("max-iter-u32-overflow", BASE + "[solver]\nmax_iter = 4294967296\n", []),
    ("ipopt-reserved", BASE + "[solver.ipopt]\ntol = 1e-3\n", []),
    ("ipopt-bad-name", BASE + "[solver.ipopt]\n\"bad name\" = 1\n", []),
    ("ipopt-array-value", BASE + "[solver.ipopt]\nmu_init = [1, 2]\n", []),
    ("ipopt-int-overflow", BASE + "[solver.ipopt]\nmax_soc = 3000000000\n", []),
    ("ipopt-nul-string", BASE + "[solver.ipopt]\nlinear_solver = \"mu\\u0000mps\"\n", []),
    ("ipopt-nan", BASE + "[solver.ipopt]\nmu_init = nan\n", []),
    ("valid-new-keys", BASE + "[penalty]\nsamples_per_step = 4\nensure_clearance = 0.1\n[solver]\nformulation = \"single-shooting\"\n".replace("[solver]", "[initial_guess]\nstrategy = \"multi-start\"\n[solver]"), []),
    ("samples-zero", BASE + "[penalty]\nsamples_per_step = 0\n", []),
    ("samples-huge", BASE + "[penalty]\nsamples_per_step = 65\n", []),
    ("samples-times-obstacles", BASE.replace("steps = 20", "steps = 100000") + "[[obstacles]]\nmin = [0, 0]\nmax = [1, 1]\n" * 156 + "[penalty]\nsamples_per_step = 64\n", []),
    ("ensure-clearance-negative", BASE + "[penalty]\nensure_clearance = -0.1\n", []),
    ("goal-tolerance-nan", BASE.replace("position = [10.0, 8.0]", "position = [10.0, 8.0]\ntolerance = nan"), []),
    ("strategy-unknown", BASE + "[initial_guess]\nstrategy = \"random\"\n", []),
    ("formulation-unknown", BASE + "[solver]\nformulation = 3\n", []),
    ("from-csv-missing", BASE + "[initial_guess]\nfrom_csv = \"does/not/exist.csv\"\n", []),
    ("from-csv-not-string", BASE + "[initial_guess]\nfrom_csv = [1]\n", []),
    ("unknown-top-key", BASE + "[extra]\nx = 1\n", []),
    ("unknown-nested-key", base_with("dt = 0.25", "dt = 0.25\nunits = \"s\""), []),
    ("missing-horizon", BASE.replace("[horizon]\nsteps = 20\ndt = 0.25\n", ""), []),
    ("missing-dt", BASE.replace("dt = 0.25\n", ""), []),
    ("unicode-keys", BASE + "[\"horizon\u00e9\"]\n\"\u043a\u043b\u044e\u0447\" = 1\n", []),
    ("unicode-emoji-key", base_with("dt = 0.25", "dt = 0.25\n\"\U0001F680\" = 1"), []),
    ("unicode-value", base_with("position = [0.0, 0.0]", "position = [\"\u00fc\", \"\u2603\"]"), []),
    ("newline-in-key", BASE + "[weights.\"multi\nline\"]\n", []),
    ("escaped-newline-key", BASE + "[penalty]\n\"al\\npha\" = 1\n", []),
    ("deep-tables", BASE + "[" + ".".join(["d"] * 60) + "]\nx = 1\n", []),
    ("deep-arrays", BASE + "deep = " + "[" * 100 + "]" * 100 + "\n", []),
    ("deep-inline-tables", BASE + "deep = " + "{a = " * 60 + "1" + " }" * 60 + "\n", []),
    ("syntax-unterminated-string", base_with("dt = 0.25", "dt = \"0.25"), []),
    ("syntax-duplicate-key", base_with("dt = 0.25", "dt = 0.25\ndt = 0.5"), []),
    ("syntax-duplicate-table", BASE + "[horizon]\n", []),
    ("syntax-open-bracket", "[horizon\nsteps = 1\n", []),
    ("syntax-multibyte-error", "\u00e9\u00e9\u00e9 = = \u2603\n", []),
    ("empty", "", []),
    ("only-comment", "# nothing\n", []),
    # --- overrides ---
    ("set-from-nothing", "", FROM_NOTHING),
    ("set-from-nothing-obstacles", "", FROM_NOTHING + ["obstacles=[{min=[2,3],max=[4,7]}]"]),
    ("set-replace-obstacles", BASE, ["obstacles=[{min=[2,3],max=[4,7]}, {min=[5,5], max=[6,6]}]"]),
    ("set-empty-obstacles", BASE, ["obstacles=[]"]),
    ("set-obstacle-index", BASE, ["obstacles.0.min=[2,3]", "obstacles.0.max.1=7.5"]),
    ("set-obstacle-index-out-of-range", BASE, ["obstacles.5.min=[0,0]"]),
    ("set-huge-index", BASE, ["obstacles.18446744073709551616.min=[0,0]"]),
    ("set-element", BASE, ["goal.position.1=7.5"]),
    ("set-element-out-of-range", BASE, ["goal.position.9=1"]),
    ("set-not-container", BASE, ["horizon.steps.x=1"]),
    ("set-nan", BASE, ["horizon.dt=nan"]),
    ("set-inf", BASE, ["weights.obstacle=inf"]),
    ("set-negative-weight", BASE, ["weights.terminal=-1"]),
    ("set-huge-steps", BASE, ["horizon.steps=1000000000"]),
    ("set-too-many-penalty-terms", BASE, ["horizon.steps=100000", "penalty.samples_per_step=64", "obstacles=[" + ",".join(["{min=[0,0],max=[1,1]}"] * 157) + "]"]),
    ("set-bare-word", BASE, ["initial_guess.strategy=multi-start"]),
    ("set-bare-word-valid-key", BASE, ["weights.control=abc"]),
    ("set-missing-equals", BASE, ["weights.obstacle"]),
    ("set-empty-key-part", BASE, ["weights..obstacle=1"]),
    ("set-empty-key", BASE, ["=1"]),
    ("set-empty-value", BASE, ["weights.obstacle="]),
    ("set-broken-toml", BASE, ["goal.position=[9,7"]),
    ("set-spaces", BASE, ["  weights . obstacle  =  250  "]),
    ("set-quoted-string", BASE, ['solver.ipopt.mu_strategy="adaptive"']),
    ("set-ipopt-reserved", BASE, ["solver.ipopt.sb=no"]),
    ("set-table-value", BASE, ["limits={max_accel=[1,2]}"]),
    ("set-replace-root-section", BASE, ["horizon=5"]),
    ("set-deep-key", BASE, [".".join(["k"] * 200) + "=1"]),
    ("set-newline-in-argument", BASE, ["weights.obstacle=1\n2"]),
    ("set-newline-in-key", BASE, ["weights.ob\nstacle=1"]),
    ("set-unicode-key", BASE, ["weights.\u00fcber=1"]),
    ("set-order-last-wins", BASE, ["horizon.steps=0", "horizon.steps=10"]),
    ("set-then-invalid-origin", BASE, ["horizon.dt=-1"]),
    ("set-many", BASE, ["weights.control=%d" % i for i in range(32)]),
    # Accepted by Ipopt's name check but unusable: refused by validation (issue 8, C9).
    ("ipopt-warm-start-init-point", BASE + "[solver.ipopt]\nwarm_start_init_point = true\n", []),
    ("ipopt-ma97", BASE, ['solver.ipopt.linear_solver="ma97"']),
    # The hard limits beyond max_accel.
    ("valid-limits", base_with("max_accel = 3.0", "max_accel = 3.0\nmax_velocity = [3, 2.5]\nmax_speed = 3.2\nmax_accel_norm = 2"), []),
    ("limits-speed-zero", base_with("max_accel = 3.0", "max_accel = 3.0\nmax_speed = 0"), []),
    ("limits-velocity-three", base_with("max_accel = 3.0", "max_accel = 3.0\nmax_velocity = [1, 2, 3]"), []),
    ("limits-accel-norm-string", base_with("max_accel = 3.0", "max_accel = 3.0\nmax_accel_norm = \"fast\""), []),
    ("limits-start-beyond-speed", BASE, ["start.velocity=[3,4]", "limits.max_speed=4.9"]),
    ("valid-limits-single-shooting", BASE, ["limits.max_velocity=2", 'solver.formulation="single-shooting"']),
    # 3D: the length of start.position decides; every other vector must agree (issue 11).
    ("valid-3d-box", BASE3D, []),
    ("valid-3d-from-2d-by-set", BASE, ["start.position=[0,0,1]", "goal.position=[10,8,2]", "obstacles=[{min=[3.5,2.5,0],max=[6.2,5.5,3]}]"]),
    ("3d-velocity-two-numbers", BASE3D, ["start.velocity=[1,0]"]),
    ("3d-obstacle-flat-in-z", BASE3D, ["obstacles.0.max=[6.2,5.5,0]"]),
    ("3d-goal-two-numbers", BASE3D, ["goal.position=[10,8]"]),
    ("3d-accel-two-axes", BASE3D, ["limits.max_accel=[3,3]"]),
    ("3d-four-numbers", BASE3D, ["start.position=[0,0,0,0]"]),
    ("valid-3d-per-axis", BASE3D, ["limits.max_accel=[3,3,1.5]", "initial_guess.accel=[1,1,0.5]", "goal.velocity=[0,0,-0.5]"]),
    ("valid-3d-limits", BASE3D, ["limits.max_velocity=[3,2.5,1]", "limits.max_speed=3.2", "limits.max_accel_norm=2"]),
    ("3d-start-beyond-speed", BASE3D, ["start.velocity=[1,2,2]", "limits.max_speed=2.9"]),
    ("3d-velocity-limit-two-axes", BASE3D, ["limits.max_velocity=[3,3]"]),
]


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    for old in list(OUT.glob("[0-9][0-9][0-9]-*.in")) + list(OUT.glob("config-*.in")):
        old.unlink()
    for cfg in sorted((ROOT / "configs").glob("*.toml")):
        (OUT / f"config-{cfg.name}.in").write_bytes(cfg.read_bytes())
    for i, (name, text, args) in enumerate(CASES):
        data = text.encode()
        for a in args:
            data += SEP + a.encode()
        (OUT / f"{i:03d}-{name}.in").write_bytes(data)
    print(f"wrote {len(CASES)} crafted cases and the configs to {OUT}")


if __name__ == "__main__":
    main()
