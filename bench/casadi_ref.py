#!/usr/bin/env python3
"""casadi_ref.py: the seed trajectory NLP in CasADi (Opti stack, multiple shooting), the one
independent implementation of plan's problem: it writes the reference CSVs in tests/reference/
and is the CasADi peer in the benchmarks (bench/run.sh).

Usage: casadi_ref.py CONFIG.toml [--csv FILE.csv] [--json FILE.json] [--print-level 0..12]
                     [--init TRAJECTORY.csv] [--random-starts K [--seed S]]
       (--out FILE.csv is the same as --csv)

Reads a planner TOML config (horizon, start, goal, limits, weights, [[obstacles]],
penalty.alpha, penalty.samples_per_step, initial_guess.accel, solver.max_iter, solver.tol) and
solves

  min  w_u sum |u_k|^2 + w_s sum |u_{k+1} - u_k|^2 + w_t |x_N - x_goal|^2
       + (w_o/S) sum_{k=0}^{N-1} sum_{j=1}^{S} sum_obstacles P(p_k + v_k tau_j + 1/2 u_k tau_j^2)
  s.t. x_0 = start, x_{k+1} = A x_k + B u_k, |a_x| <= a_max_x, |a_y| <= a_max_y,
       and when configured |v_k,i| <= max_velocity_i, |v_k| <= max_speed (k = 1..N),
       |u_k| <= max_accel_norm (k = 0..N-1),

tau_j = j dt/S (S = penalty.samples_per_step, default 1; the sample j = S is the knot p_{k+1}
itself, so S = 1 is the seed's sum over p_1..p_N), or with weights.scale = "per-second" the same
terms as integrals over time: w_u sum |u_k|^2 dt + w_s sum |(u_{k+1} - u_k)/dt|^2 dt
+ w_t |x_N - x_goal|^2 + (w_o/S) sum ... P(...) dt,
P(p) = sp(px - xmin) sp(xmax - px) sp(py - ymin) sp(ymax - py), sp(z) = ln(1 + e^(alpha z))/alpha,
from the seed's guess (X = 0, U = +accel for k < N/2, -accel after), or with --init from the
states and controls of a trajectory CSV (plan's own format, same N and dt; e.g. the start
multi-start chose, or plan's converged result, to check it as a local optimum of this model),
with Ipopt (CasADi's bundled build, MUMPS), tol and max_iter from the config, sb=yes, no option
file. Keys the script does not model (penalty.ensure_clearance, another initial_guess.strategy,
initial_guess.from_csv, solver.formulation, [solver.ipopt]) are refused, so a reference is never
silently computed for another problem. (An ensure_clearance round's refined problem is a plain
config with its inflated obstacles and samples_per_step written out.)

With --random-starts K the same NLP is solved K + 1 times: from the seed's guess (or --init),
then from K random starts drawn deterministically from --seed S (numpy's PCG64): each a
polyline start -> 1 to 3 waypoints -> goal, the waypoints uniform in the bounding box of start,
goal and obstacles grown by 2 m and ordered along start -> goal, smoothed by a moving average
and flown at constant speed over the N + 1 knots (velocities the forward differences, controls
their differences clipped to max_accel). Every start's status, iterations and cost are
reported; the best converged one (lowest cost, the earlier start on a tie) is written and its
figures are the result's. So the reported cost is the best local optimum found, an upper bound
on the global one, found without plan's route search.

Writes the trajectory CSV (k,t,px,py,vx,vy,ax,ay; 12 significant digits, the precision of
tests/reference/; the last row has no control) and prints one JSON line on stderr: ok, status,
iterations, cost, terminal_position_error and timings (with --random-starts also seed,
random_starts, best_start, converged and starts[]: guess, ok, status, iterations, cost).
Exit status 0 on a successful solve (with --random-starts: of some start), 1 otherwise, 2 on a
config it cannot model.
"""
import argparse
import json
import sys
import time

T_START = time.perf_counter()

import tomllib  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

T_IMPORTED = time.perf_counter()


def fail(message):
    print(f"casadi_ref: {message}", file=sys.stderr)
    sys.exit(2)


def pair(v, what):
    """A scalar means the same value on both axes; a list must have two entries."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return [float(v), float(v)]
    if isinstance(v, list) and len(v) == 2:
        return [float(v[0]), float(v[1])]
    fail(f"{what} must be a number or a 2-element list, got {v!r}")


# Keys outside the seed formulation, with the value that means "as the seed".
NOT_MODELLED = {
    ("penalty", "ensure_clearance"): None,
    ("initial_guess", "strategy"): "bang-bang",
    ("initial_guess", "from_csv"): None,
    ("solver", "formulation"): "multiple-shooting",
    ("solver", "ipopt"): None,
}


# Every key of plan's config schema (src/io/config/raw.rs). Anything else is refused, as plan
# refuses it, so a misspelt key never yields a reference of the default problem. goal.tolerance,
# goal.velocity_tolerance and solver.print_level only judge or show a result: read and unused.
SCHEMA = {
    "horizon": {"steps", "dt"},
    "start": {"position", "velocity"},
    "goal": {"position", "velocity", "tolerance", "velocity_tolerance"},
    "limits": {"max_accel", "max_velocity", "max_speed", "max_accel_norm"},
    "weights": {"control", "smoothness", "terminal", "obstacle", "scale"},
    "obstacles": {"min", "max"},
    "penalty": {"alpha", "samples_per_step", "ensure_clearance"},
    "initial_guess": {"accel", "strategy", "from_csv"},
    "solver": {"max_iter", "tol", "print_level", "formulation", "ipopt"},
    # How --export-crazyflie writes a plan; not part of the problem: read and unused.
    "export": {"altitude", "yaw", "max_pieces"},
}


def check_keys(path, c):
    for table, value in c.items():
        if table not in SCHEMA:
            fail(f"{path}: unknown table or key `{table}`")
        entries = value if table == "obstacles" and isinstance(value, list) else [value]
        for entry in entries:
            if not isinstance(entry, dict):
                fail(f"{path}: `{table}` must be a table")
            for key in entry:
                if key not in SCHEMA[table]:
                    fail(f"{path}: unknown key `{table}.{key}`")


def load_config(path):
    try:
        with open(path, "rb") as f:
            c = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        fail(f"{path}: {e}")
    check_keys(path, c)
    for (table, key), seed in NOT_MODELLED.items():
        value = c.get(table, {}).get(key, seed)
        if value != seed:
            fail(f"{path}: `{table}.{key}` = {value!r} is not part of the seed formulation this script models")
    try:
        hz, st, gl, w = c["horizon"], c["start"], c["goal"], c["weights"]
        return dict(
            N=int(hz["steps"]),
            dt=float(hz["dt"]),
            x0=np.array(pair(st["position"], "start.position") + pair(st.get("velocity", 0.0), "start.velocity")),
            xg=np.array(pair(gl["position"], "goal.position") + pair(gl.get("velocity", 0.0), "goal.velocity")),
            amax=pair(c["limits"]["max_accel"], "limits.max_accel"),
            vmax=(pair(c["limits"]["max_velocity"], "limits.max_velocity")
                  if "max_velocity" in c["limits"] else None),
            smax=float(c["limits"]["max_speed"]) if "max_speed" in c["limits"] else None,
            anorm=float(c["limits"]["max_accel_norm"]) if "max_accel_norm" in c["limits"] else None,
            wu=float(w["control"]),
            ws=float(w["smoothness"]),
            wt=float(w["terminal"]),
            wo=float(w["obstacle"]),
            scale=scale(path, w.get("scale", "per-step")),
            obstacles=[(pair(o["min"], "obstacles.min"), pair(o["max"], "obstacles.max"))
                       for o in c.get("obstacles", [])],
            alpha=float(c.get("penalty", {}).get("alpha", 10.0)),
            samples=samples_per_step(path, c.get("penalty", {}).get("samples_per_step", 1)),
            guess=pair(c.get("initial_guess", {}).get("accel", 1.5), "initial_guess.accel"),
            max_iter=int(c.get("solver", {}).get("max_iter", 1000)),
            tol=float(c.get("solver", {}).get("tol", 1e-8)),
        )
    except KeyError as e:
        fail(f"{path}: missing required key {e}")


def scale(path, v):
    if v not in ("per-step", "per-second"):
        fail(f"{path}: `weights.scale` must be \"per-step\" or \"per-second\", got {v!r}")
    return v


def samples_per_step(path, v):
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        fail(f"{path}: `penalty.samples_per_step` must be an integer >= 1, got {v!r}")
    return v


def read_init(path, cfg):
    """States and controls (N+1 x 4, N x 2) of a plan trajectory CSV on the config's grid."""
    N, dt = cfg["N"], cfg["dt"]
    try:
        with open(path) as f:
            lines = [ln.strip() for ln in f if ln.strip()]
    except OSError as e:
        fail(f"--init {path}: {e}")
    header = lines[0].split(",")
    want = ["k", "t", "px", "py", "vx", "vy", "ax", "ay"]
    if header[:8] != want:
        fail(f"--init {path}: header must start with {','.join(want)}, got {lines[0]!r}")
    rows = [ln.split(",") for ln in lines[1:]]
    if len(rows) != N + 1:
        fail(f"--init {path}: {len(rows)} rows, the config's horizon needs N + 1 = {N + 1}")
    Xi, Ui = np.zeros((N + 1, 4)), np.zeros((N, 2))
    for k, r in enumerate(rows):
        try:
            if int(r[0]) != k or abs(float(r[1]) - k * dt) > 1e-9 * max(1.0, k * dt):
                fail(f"--init {path}: row {k + 1} has k,t = {r[0]},{r[1]}, expected {k},{k * dt:g}")
            Xi[k] = [float(x) for x in r[2:6]]
            if k < N:
                Ui[k] = [float(x) for x in r[6:8]]
        except (ValueError, IndexError):
            fail(f"--init {path}: row {k + 1} is not k,t,px,py,vx,vy,ax,ay numbers: {','.join(r)!r}")
    return Xi, Ui


def softplus(z, alpha):
    """ln(1 + e^(alpha z))/alpha in its overflow-free form (as plan's src/model/cost.rs)."""
    az = alpha * z
    return (ca.fmax(az, 0) + ca.log1p(ca.exp(-ca.fabs(az)))) / alpha


def build(cfg):
    """The Opti problem; row k of X is x_k, row k of U is u_k."""
    N, dt, alpha = cfg["N"], cfg["dt"], cfg["alpha"]
    A = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]])
    B = np.array([[0.5 * dt**2, 0], [0, 0.5 * dt**2], [dt, 0], [0, dt]])
    xg = cfg["xg"]

    def penalty(px, py):
        s = 0
        for (xmin, ymin), (xmax, ymax) in cfg["obstacles"]:
            s = s + (softplus(px - xmin, alpha) * softplus(xmax - px, alpha)
                     * softplus(py - ymin, alpha) * softplus(ymax - py, alpha))
        return s

    opti = ca.Opti()
    U = opti.variable(N, 2)
    X = opti.variable(N + 1, 4)
    opti.subject_to(X[0, :].T == cfg["x0"])
    for k in range(N):
        opti.subject_to(X[k + 1, :].T == A @ X[k, :].T + B @ U[k, :].T)
    S = cfg["samples"]
    if cfg["scale"] == "per-second":
        # Integrals over time of the piecewise-constant control, its jerk (u_{k+1} - u_k)/dt and
        # the penalty (the S samples of each interval share its dt); the terminal term as is.
        J = (cfg["wu"] * dt * ca.sumsqr(U) + cfg["ws"] * dt * ca.sumsqr((U[1:, :] - U[:-1, :]) / dt)
             + cfg["wt"] * ca.sumsqr(X[N, :].T - xg))
        P = 0
        for k in range(1, N + 1):
            P += penalty(X[k, 0], X[k, 1])
        for j in range(1, S):
            tau = j * dt / S
            for k in range(N):
                P += penalty(X[k, 0] + tau * X[k, 2] + 0.5 * tau**2 * U[k, 0],
                             X[k, 1] + tau * X[k, 3] + 0.5 * tau**2 * U[k, 1])
        J += cfg["wo"] * dt / S * P
        return finish(opti, cfg, X, U, J)
    J = (cfg["wu"] * ca.sumsqr(U) + cfg["ws"] * ca.sumsqr(U[1:, :] - U[:-1, :])
         + cfg["wt"] * ca.sumsqr(X[N, :].T - xg))
    if S == 1:
        # The seed's term, written as it was so the five seed references stay byte-identical.
        for k in range(1, N + 1):
            J += cfg["wo"] * penalty(X[k, 0], X[k, 1])
    else:
        # As plan's src/model/cost.rs: the knots p_1..p_N (the samples j = S), then the
        # in-between samples p_k + v_k tau + 1/2 u_k tau^2, tau = j dt/S, j = 1..S-1; all w_o/S.
        P = 0
        for k in range(1, N + 1):
            P += penalty(X[k, 0], X[k, 1])
        for j in range(1, S):
            tau = j * dt / S
            for k in range(N):
                P += penalty(X[k, 0] + tau * X[k, 2] + 0.5 * tau**2 * U[k, 0],
                             X[k, 1] + tau * X[k, 3] + 0.5 * tau**2 * U[k, 1])
        J += cfg["wo"] / S * P
    return finish(opti, cfg, X, U, J)


def finish(opti, cfg, X, U, J):
    """The objective, the bounds and the starting point of the Opti problem `build` made."""
    N = cfg["N"]
    opti.minimize(J)
    amax = cfg["amax"]
    opti.subject_to(opti.bounded(-amax[0], U[:, 0], amax[0]))
    opti.subject_to(opti.bounded(-amax[1], U[:, 1], amax[1]))
    # The other limits, written plainly (plan scales its rows by the limit; the feasible set is
    # the same): |v_k,i| <= vmax_i and |v_k|^2 <= smax^2 at the knots k = 1..N, |u_k|^2 <= a^2.
    if cfg["vmax"] is not None:
        for i in range(2):
            opti.subject_to(opti.bounded(-cfg["vmax"][i], X[1:, 2 + i], cfg["vmax"][i]))
    if cfg["smax"] is not None:
        for k in range(1, N + 1):
            opti.subject_to(X[k, 2] ** 2 + X[k, 3] ** 2 <= cfg["smax"] ** 2)
    if cfg["anorm"] is not None:
        for k in range(N):
            opti.subject_to(U[k, 0] ** 2 + U[k, 1] ** 2 <= cfg["anorm"] ** 2)

    # The seed's guess: X = 0 (CasADi's default), U = +accel for k < N/2, -accel after.
    guess = cfg["guess"]
    ui = np.zeros((N, 2))
    ui[:N // 2, :] = guess
    ui[N // 2:, :] = [-guess[0], -guess[1]]
    if cfg.get("init") is not None:
        Xi, ui = cfg["init"]
        opti.set_initial(X, Xi)
    opti.set_initial(U, ui)
    return opti, X, U, J


def write_csv(path, cfg, Xs, Us):
    N, dt = cfg["N"], cfg["dt"]
    with open(path, "w") as f:
        f.write("k,t,px,py,vx,vy,ax,ay\n")
        for k in range(N + 1):
            u = ("%.12g" % Us[k, 0], "%.12g" % Us[k, 1]) if k < N else ("", "")
            f.write("%d,%.12g,%.12g,%.12g,%.12g,%.12g,%s,%s\n" % (k, k * dt, *Xs[k], *u))


def random_start(cfg, rng):
    """One random detour (states N+1 x 4, controls N x 2): start -> 1..3 waypoints uniform in the
    bounding box of start, goal and obstacles grown by 2 m, ordered along start -> goal, the
    corners smoothed by a moving average, at constant speed over the knots."""
    N, dt = cfg["N"], cfg["dt"]
    p0, pg = cfg["x0"][:2], cfg["xg"][:2]
    corners = [p0, pg] + [np.array(c) for o in cfg["obstacles"] for c in o]
    lo, hi = np.min(corners, axis=0) - 2.0, np.max(corners, axis=0) + 2.0
    m = int(rng.integers(1, 4))
    W = rng.uniform(lo, hi, size=(m, 2))
    d = pg - p0
    W = W[np.argsort(W @ d, kind="stable")]
    W = np.vstack([p0, W, pg])
    L = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    s = np.linspace(0, L[-1], 4 * N + 1)
    P = np.stack([np.interp(s, L, W[:, 0]), np.interp(s, L, W[:, 1])], 1)
    # A moving average over a tenth of the polyline (ends held), then resampled at constant speed.
    h = max(1, (4 * N) // 20)
    Q = np.vstack([np.repeat(P[:1], h, 0), P, np.repeat(P[-1:], h, 0)])
    kernel = np.ones(2 * h + 1) / (2 * h + 1)
    P = np.stack([np.convolve(Q[:, i], kernel, mode="valid") for i in range(2)], 1)
    L = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    s = np.linspace(0, L[-1], N + 1)
    X = np.zeros((N + 1, 4))
    X[:, 0], X[:, 1] = np.interp(s, L, P[:, 0]), np.interp(s, L, P[:, 1])
    X[:-1, 2:] = np.diff(X[:, :2], axis=0) / dt
    U = np.diff(X[:, 2:], axis=0) / dt
    U = np.clip(U, -np.array(cfg["amax"]), np.array(cfg["amax"]))
    return X, U


def solve(opti, X, U, J, cfg):
    """One solve from the initial values set on `opti`: ok, stats, states, controls, cost."""
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol = opti.debug
        ok = False
    N = cfg["N"]
    Xs = np.asarray(sol.value(X)).reshape(N + 1, 4)
    Us = np.asarray(sol.value(U)).reshape(N, 2)
    return ok, opti.stats(), Xs, Us, float(sol.value(J))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--csv", "--out", dest="csv", help="trajectory CSV to write")
    ap.add_argument("--json", help="also write the result line to this file")
    ap.add_argument("--init", help="start from this trajectory CSV (k,t,px,py,vx,vy,ax,ay) instead of the seed's guess")
    ap.add_argument("--print-level", type=int, default=0, help="Ipopt print_level (output on stdout)")
    ap.add_argument("--random-starts", type=int, metavar="K",
                    help="also solve from K random detours and keep the best converged start")
    ap.add_argument("--seed", type=int, default=0, help="the random starts' seed (default 0)")
    args = ap.parse_args()
    if args.random_starts is not None and args.random_starts < 0:
        fail("--random-starts must be >= 0")

    cfg = load_config(args.config)
    cfg["init"] = read_init(args.init, cfg) if args.init else None
    t0 = time.perf_counter()
    opti, X, U, J = build(cfg)
    opti.solver("ipopt", {"print_time": False, "record_time": True},
                {"max_iter": cfg["max_iter"], "tol": cfg["tol"], "print_level": args.print_level,
                 "sb": "yes", "option_file_name": ""})
    t1 = time.perf_counter()
    if args.random_starts is not None:
        return many_starts(args, cfg, opti, X, U, J, t0, t1)
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol = opti.debug
        ok = False
    t2 = time.perf_counter()
    stats = opti.stats()
    N = cfg["N"]
    Xs = np.asarray(sol.value(X)).reshape(N + 1, 4)
    Us = np.asarray(sol.value(U)).reshape(N, 2)
    if args.csv:
        write_csv(args.csv, cfg, Xs, Us)
    t3 = time.perf_counter()
    result = dict(ok=ok, status=stats["return_status"], iterations=stats["iter_count"],
                  cost=float(sol.value(J)),
                  terminal_position_error=float(np.linalg.norm(Xs[N, :2] - cfg["xg"][:2])),
                  N=N, dt=cfg["dt"], import_s=T_IMPORTED - T_START, build_s=t1 - t0, solve_s=t2 - t1,
                  ipopt_wall_s=stats.get("t_wall_total"), write_s=t3 - t2, total_s=t3 - T_START)
    print(json.dumps(result), file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0 if ok else 1


def many_starts(args, cfg, opti, X, U, J, t0, t1):
    """--random-starts: the seed's guess (or --init) as start 0, then K random detours; writes
    and reports the cheapest converged start."""
    N = cfg["N"]
    rng = np.random.default_rng(args.seed)
    starts, best = [], None
    for i in range(args.random_starts + 1):
        if i > 0:
            Xi, Ui = random_start(cfg, rng)
            opti.set_initial(X, Xi)
            opti.set_initial(U, Ui)
        ok, stats, Xs, Us, cost = solve(opti, X, U, J, cfg)
        starts.append(dict(guess="init" if i == 0 and cfg.get("init") is not None else
                           "seed" if i == 0 else "random", ok=ok, status=stats["return_status"],
                           iterations=stats["iter_count"], cost=cost))
        if ok and (best is None or cost < best[0]):
            best = (cost, i, stats, Xs, Us)
    t2 = time.perf_counter()
    ok = best is not None
    if ok:
        cost, i, stats, Xs, Us = best
        if args.csv:
            write_csv(args.csv, cfg, Xs, Us)
    t3 = time.perf_counter()
    result = dict(ok=ok, status=stats["return_status"] if ok else "no start converged",
                  iterations=stats["iter_count"] if ok else None, cost=cost if ok else None,
                  terminal_position_error=float(np.linalg.norm(Xs[N, :2] - cfg["xg"][:2])) if ok else None,
                  N=N, dt=cfg["dt"], seed=args.seed, random_starts=args.random_starts,
                  best_start=i if ok else None, converged=sum(s["ok"] for s in starts),
                  import_s=T_IMPORTED - T_START, build_s=t1 - t0, solve_s=t2 - t1, write_s=t3 - t2,
                  total_s=t3 - T_START, starts=starts)
    print(json.dumps(result), file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
