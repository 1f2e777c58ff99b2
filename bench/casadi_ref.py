#!/usr/bin/env python3
"""casadi_ref.py: the seed trajectory NLP in CasADi (Opti stack, multiple shooting), the one
independent implementation of plan's problem: it writes the reference CSVs in tests/reference/
and is the CasADi peer in the benchmarks (bench/run.sh).

Usage: casadi_ref.py CONFIG.toml [--csv FILE.csv] [--json FILE.json] [--print-level 0..12]
                     [--init TRAJECTORY.csv] [--random-starts K [--seed S]]
       (--out FILE.csv is the same as --csv)

Reads a planner TOML config (horizon, start, goal, limits, weights, [[obstacles]],
penalty.alpha, penalty.samples_per_step, initial_guess.accel, solver.max_iter, solver.tol,
vehicle.radius, [workspace]) in
D = 2 or 3 dimensions, D the length of start.position as for plan (every other vector must have
D numbers; a number means the same on every axis), and solves

  min  w_u sum |u_k|^2 + w_s sum |u_{k+1} - u_k|^2 + w_t |x_N - x_goal|^2
       + (w_o/S) sum_{k=0}^{N-1} sum_{j=1}^{S} sum_obstacles P(p_k + v_k tau_j + 1/2 u_k tau_j^2)
  s.t. x_0 = start, x_{k+1} = A x_k + B u_k, |a_i| <= a_max_i (i = x, y[, z]),
       and when configured |v_k,i| <= max_velocity_i, |v_k| <= max_speed (k = 1..N),
       |u_k| <= max_accel_norm (k = 0..N-1), and with a [workspace] every piece's Bezier points
       p_k, p_k + v_k dt/2 inside the workspace less vehicle.radius,

tau_j = j dt/S (S = penalty.samples_per_step, default 1; the sample j = S is the knot p_{k+1}
itself, so S = 1 is the seed's sum over p_1..p_N), or with weights.scale = "per-second" the same
terms as integrals over time: w_u sum |u_k|^2 dt + w_s sum |(u_{k+1} - u_k)/dt|^2 dt
+ w_t |x_N - x_goal|^2 + (w_o/S) sum ... P(...) dt,
P(p) = sp(px - xmin) sp(xmax - px) sp(py - ymin) sp(ymax - py) [sp(pz - zmin) sp(zmax - pz)],
sp(z) = ln(1 + e^(alpha z))/alpha (each box grown by vehicle.radius and, with a workspace, mirrored
through the walls it reaches: penalty_boxes), x = (p, v) with A, B the exact zero-order hold on each axis,
from the seed's guess (2D: X = 0, U = +accel for k < N/2, -accel after; 3D: plan's per-axis
guess, X_k = x_0, U_k = +-accel towards the goal on each axis, switching sign at N/2), or with
--init from the states and controls of a trajectory CSV (plan's own format, same N and dt; e.g. the start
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

Writes the trajectory CSV (k,t,px,py,vx,vy,ax,ay, in 3D k,t,px,py,pz,vx,vy,vz,ax,ay,az; 12
significant digits, the precision of tests/reference/; the last row has no control) and prints
one JSON line on stderr: ok, status, iterations, cost, terminal_position_error, dimension, N,
dt and timings (import_s, build_s, solve_s, ipopt_wall_s: Ipopt's own wall time from CasADi's
stats, write_s, total_s from the interpreter's start; with --random-starts also seed,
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


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def vector(v, what, D):
    """A scalar means the same value on every axis; a list must have D numbers (D = 2 or 3, the
    length of start.position)."""
    if is_number(v):
        return [float(v)] * D
    if isinstance(v, list) and len(v) == D and all(is_number(x) for x in v):
        return [float(x) for x in v]
    fail(f"{what} must be a number or a {D}-element list (start.position has {D}), got {v!r}")


def dimension(path, c):
    """2 or 3: the length of start.position, as plan decides it."""
    position = c.get("start", {}).get("position")
    if isinstance(position, list) and len(position) in (2, 3):
        return len(position)
    fail(f"{path}: `start.position` must be [x, y] or [x, y, z], got {position!r}")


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
    # The body and the room (src/model/body.rs, room.rs; the penalty's boxes in src/model/cost.rs).
    "vehicle": {"radius"},
    "workspace": {"min", "max"},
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
        D = dimension(path, c)
        return dict(
            D=D,
            N=int(hz["steps"]),
            dt=float(hz["dt"]),
            x0=np.array(vector(st["position"], "start.position", D)
                        + vector(st.get("velocity", 0.0), "start.velocity", D)),
            xg=np.array(vector(gl["position"], "goal.position", D)
                        + vector(gl.get("velocity", 0.0), "goal.velocity", D)),
            amax=vector(c["limits"]["max_accel"], "limits.max_accel", D),
            vmax=(vector(c["limits"]["max_velocity"], "limits.max_velocity", D)
                  if "max_velocity" in c["limits"] else None),
            smax=float(c["limits"]["max_speed"]) if "max_speed" in c["limits"] else None,
            anorm=float(c["limits"]["max_accel_norm"]) if "max_accel_norm" in c["limits"] else None,
            wu=float(w["control"]),
            ws=float(w["smoothness"]),
            wt=float(w["terminal"]),
            wo=float(w["obstacle"]),
            scale=scale(path, w.get("scale", "per-step")),
            obstacles=[(vector(o["min"], "obstacles.min", D), vector(o["max"], "obstacles.max", D))
                       for o in c.get("obstacles", [])],
            alpha=float(c.get("penalty", {}).get("alpha", 10.0)),
            samples=samples_per_step(path, c.get("penalty", {}).get("samples_per_step", 1)),
            guess=vector(c.get("initial_guess", {}).get("accel", 1.5), "initial_guess.accel", D),
            radius=float(c.get("vehicle", {}).get("radius", 0.0)),
            workspace=((vector(c["workspace"]["min"], "workspace.min", D),
                        vector(c["workspace"]["max"], "workspace.max", D)) if "workspace" in c else None),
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


def header(D):
    """plan's trajectory CSV header in D dimensions (k,t,px,py,vx,vy,ax,ay in 2D)."""
    axes = "xyz"[:D]
    return ["k", "t"] + [q + a for q in "pva" for a in axes]


def read_init(path, cfg):
    """States and controls (N+1 x 2D, N x D) of a plan trajectory CSV on the config's grid."""
    N, dt, D = cfg["N"], cfg["dt"], cfg["D"]
    try:
        with open(path) as f:
            lines = [ln.strip() for ln in f if ln.strip()]
    except OSError as e:
        fail(f"--init {path}: {e}")
    want = header(D)
    if lines[0].split(",")[:len(want)] != want:
        fail(f"--init {path}: header must start with {','.join(want)}, got {lines[0]!r}")
    rows = [ln.split(",") for ln in lines[1:]]
    if len(rows) != N + 1:
        fail(f"--init {path}: {len(rows)} rows, the config's horizon needs N + 1 = {N + 1}")
    Xi, Ui = np.zeros((N + 1, 2 * D)), np.zeros((N, D))
    for k, r in enumerate(rows):
        try:
            if int(r[0]) != k or abs(float(r[1]) - k * dt) > 1e-9 * max(1.0, k * dt):
                fail(f"--init {path}: row {k + 1} has k,t = {r[0]},{r[1]}, expected {k},{k * dt:g}")
            Xi[k] = [float(x) for x in r[2:2 + 2 * D]]
            if k < N:
                Ui[k] = [float(x) for x in r[2 + 2 * D:2 + 3 * D]]
        except (ValueError, IndexError):
            fail(f"--init {path}: row {k + 1} is not {','.join(want)} numbers: {','.join(r)!r}")
    return Xi, Ui


def softplus(z, alpha):
    """ln(1 + e^(alpha z))/alpha in its overflow-free form (as plan's src/model/cost.rs)."""
    az = alpha * z
    return (ca.fmax(az, 0) + ca.log1p(ca.exp(-ca.fabs(az)))) / alpha


def centre_room(cfg):
    """The workspace less vehicle.radius on every side: where the centre may be (or None)."""
    if cfg["workspace"] is None:
        return None
    r = cfg["radius"]
    lo, hi = cfg["workspace"]
    return [x + r for x in lo], [x - r for x in hi]


def penalty_boxes(cfg):
    """The boxes the penalty sees: each obstacle grown by vehicle.radius, then, with a workspace,
    mirrored through each wall of the centre's room it reaches on an axis (b.min <= room.min <
    b.max: b.min = room.min - (b.max - room.min); the same for max), as src/model/cost.rs."""
    r, room, out = cfg["radius"], centre_room(cfg), []
    for lo, hi in cfg["obstacles"]:
        lo, hi = [x - r for x in lo], [x + r for x in hi]
        if room is not None:
            new_lo, new_hi = list(lo), list(hi)
            for i in range(cfg["D"]):
                if lo[i] <= room[0][i] < hi[i]:
                    new_lo[i] = room[0][i] - (hi[i] - room[0][i])
                if lo[i] < room[1][i] <= hi[i]:
                    new_hi[i] = room[1][i] + (room[1][i] - lo[i])
            lo, hi = new_lo, new_hi
        out.append((lo, hi))
    return out


def build(cfg):
    """The Opti problem; row k of X is x_k, row k of U is u_k."""
    N, dt, alpha, D = cfg["N"], cfg["dt"], cfg["alpha"], cfg["D"]
    # Each axis the exact zero-order hold: p += dt v + dt^2/2 u, v += dt u (state p then v).
    I, O = np.eye(D), np.zeros((D, D))
    A = np.block([[I, dt * I], [O, I]])
    B = np.vstack([0.5 * dt**2 * I, dt * I])
    xg = cfg["xg"]

    def penalty(p):
        """Sum over the boxes of the product, in axis order, of sp(p_i - min_i) sp(max_i - p_i)."""
        s = 0
        for lo, hi in penalty_boxes(cfg):
            f = None
            for i in range(D):
                for factor in (softplus(p[i] - lo[i], alpha), softplus(hi[i] - p[i], alpha)):
                    f = factor if f is None else f * factor
            s = s + f
        return s

    def knot(k):
        return [X[k, i] for i in range(D)]

    def between(k, tau):
        """p_k + v_k tau + 1/2 u_k tau^2."""
        return [X[k, i] + tau * X[k, D + i] + 0.5 * tau**2 * U[k, i] for i in range(D)]

    opti = ca.Opti()
    U = opti.variable(N, D)
    X = opti.variable(N + 1, 2 * D)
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
            P += penalty(knot(k))
        for j in range(1, S):
            tau = j * dt / S
            for k in range(N):
                P += penalty(between(k, tau))
        J += cfg["wo"] * dt / S * P
        return finish(opti, cfg, X, U, J)
    J = (cfg["wu"] * ca.sumsqr(U) + cfg["ws"] * ca.sumsqr(U[1:, :] - U[:-1, :])
         + cfg["wt"] * ca.sumsqr(X[N, :].T - xg))
    if S == 1:
        # The seed's term, written as it was so the five seed references stay byte-identical.
        for k in range(1, N + 1):
            J += cfg["wo"] * penalty(knot(k))
    else:
        # As plan's src/model/cost.rs: the knots p_1..p_N (the samples j = S), then the
        # in-between samples p_k + v_k tau + 1/2 u_k tau^2, tau = j dt/S, j = 1..S-1; all w_o/S.
        P = 0
        for k in range(1, N + 1):
            P += penalty(knot(k))
        for j in range(1, S):
            tau = j * dt / S
            for k in range(N):
                P += penalty(between(k, tau))
        J += cfg["wo"] / S * P
    return finish(opti, cfg, X, U, J)


def finish(opti, cfg, X, U, J):
    """The objective, the bounds and the starting point of the Opti problem `build` made."""
    N, D = cfg["N"], cfg["D"]
    opti.minimize(J)
    amax = cfg["amax"]
    for i in range(D):
        opti.subject_to(opti.bounded(-amax[i], U[:, i], amax[i]))
    # The other limits, written plainly (plan scales its rows by the limit; the feasible set is
    # the same): |v_k,i| <= vmax_i and |v_k|^2 <= smax^2 at the knots k = 1..N, |u_k|^2 <= a^2.
    def squares(row):
        s = row[0] ** 2
        for e in row[1:]:
            s = s + e ** 2
        return s

    if cfg["vmax"] is not None:
        for i in range(D):
            opti.subject_to(opti.bounded(-cfg["vmax"][i], X[1:, D + i], cfg["vmax"][i]))
    if cfg["smax"] is not None:
        for k in range(1, N + 1):
            opti.subject_to(squares([X[k, D + i] for i in range(D)]) <= cfg["smax"] ** 2)
    if cfg["anorm"] is not None:
        for k in range(N):
            opti.subject_to(squares([U[k, i] for i in range(D)]) <= cfg["anorm"] ** 2)
    room = centre_room(cfg)
    if room is not None:
        # The exact path's quadratic pieces inside the room: each piece's Bezier points p_k,
        # p_k + v_k dt/2 and p_{k+1} (src/transcription/workspace_rows.rs).
        dt = cfg["dt"]
        for i in range(D):
            opti.subject_to(opti.bounded(room[0][i], X[:, i], room[1][i]))
            opti.subject_to(opti.bounded(room[0][i], X[:N, i] + 0.5 * dt * X[:N, D + i], room[1][i]))

    guess = cfg["guess"]
    ui = np.zeros((N, D))
    if D == 2:
        # The seed's guess: X = 0 (CasADi's default), U = +accel for k < N/2, -accel after
        # (plan's planar guess holds X at the start state and points each axis towards the goal:
        # the same on every 2D reference's config but alpha_asym_velocity, whose moving start
        # reaches the same optimum; kept so the references regenerate byte for byte).
        ui[:N // 2, :] = guess
        ui[N // 2:, :] = [-guess[0], -guess[1]]
    else:
        # plan's 3D guess (guess::bang_bang_guess for D = 3): X_k = x_0 at every knot, U_k = s * accel
        # for k < N/2 and -s * accel after, s_i = +1 if goal_i >= start_i, -1 otherwise.
        s = np.where(cfg["xg"][:D] >= cfg["x0"][:D], 1.0, -1.0)
        ui[:N // 2, :] = s * np.array(guess)
        ui[N // 2:, :] = -s * np.array(guess)
        opti.set_initial(X, np.tile(cfg["x0"], (N + 1, 1)))
    if cfg.get("init") is not None:
        Xi, ui = cfg["init"]
        opti.set_initial(X, Xi)
    opti.set_initial(U, ui)
    return opti, X, U, J


def write_csv(path, cfg, Xs, Us):
    N, dt, D = cfg["N"], cfg["dt"], cfg["D"]
    row = "%d,%.12g" + ",%.12g" * (2 * D) + ",%s" * D + "\n"
    with open(path, "w") as f:
        f.write(",".join(header(D)) + "\n")
        for k in range(N + 1):
            u = tuple("%.12g" % Us[k, i] for i in range(D)) if k < N else ("",) * D
            f.write(row % (k, k * dt, *Xs[k], *u))


def random_start(cfg, rng):
    """One random detour (states N+1 x 2D, controls N x D): start -> 1..3 waypoints uniform in the
    bounding box of start, goal and obstacles grown by 2 m, ordered along start -> goal, the
    corners smoothed by a moving average, at constant speed over the knots."""
    N, dt, D = cfg["N"], cfg["dt"], cfg["D"]
    p0, pg = cfg["x0"][:D], cfg["xg"][:D]
    corners = [p0, pg] + [np.array(c) for o in cfg["obstacles"] for c in o]
    lo, hi = np.min(corners, axis=0) - 2.0, np.max(corners, axis=0) + 2.0
    m = int(rng.integers(1, 4))
    W = rng.uniform(lo, hi, size=(m, D))
    d = pg - p0
    W = W[np.argsort(W @ d, kind="stable")]
    W = np.vstack([p0, W, pg])
    L = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    s = np.linspace(0, L[-1], 4 * N + 1)
    P = np.stack([np.interp(s, L, W[:, i]) for i in range(D)], 1)
    # A moving average over a tenth of the polyline (ends held), then resampled at constant speed.
    h = max(1, (4 * N) // 20)
    Q = np.vstack([np.repeat(P[:1], h, 0), P, np.repeat(P[-1:], h, 0)])
    kernel = np.ones(2 * h + 1) / (2 * h + 1)
    P = np.stack([np.convolve(Q[:, i], kernel, mode="valid") for i in range(D)], 1)
    L = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    s = np.linspace(0, L[-1], N + 1)
    X = np.zeros((N + 1, 2 * D))
    for i in range(D):
        X[:, i] = np.interp(s, L, P[:, i])
    X[:-1, D:] = np.diff(X[:, :D], axis=0) / dt
    U = np.diff(X[:, D:], axis=0) / dt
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
    N, D = cfg["N"], cfg["D"]
    Xs = np.asarray(sol.value(X)).reshape(N + 1, 2 * D)
    Us = np.asarray(sol.value(U)).reshape(N, D)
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
    N, D = cfg["N"], cfg["D"]
    Xs = np.asarray(sol.value(X)).reshape(N + 1, 2 * D)
    Us = np.asarray(sol.value(U)).reshape(N, D)
    if args.csv:
        write_csv(args.csv, cfg, Xs, Us)
    t3 = time.perf_counter()
    result = dict(ok=ok, status=stats["return_status"], iterations=stats["iter_count"],
                  cost=float(sol.value(J)),
                  terminal_position_error=float(np.linalg.norm(Xs[N, :D] - cfg["xg"][:D])),
                  dimension=D, N=N, dt=cfg["dt"], import_s=T_IMPORTED - T_START, build_s=t1 - t0, solve_s=t2 - t1,
                  ipopt_wall_s=stats.get("t_wall_total"), write_s=t3 - t2, total_s=t3 - T_START)
    print(json.dumps(result), file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0 if ok else 1


def many_starts(args, cfg, opti, X, U, J, t0, t1):
    """--random-starts: the seed's guess (or --init) as start 0, then K random detours; writes
    and reports the cheapest converged start."""
    N, D = cfg["N"], cfg["D"]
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
                  terminal_position_error=float(np.linalg.norm(Xs[N, :D] - cfg["xg"][:D])) if ok else None,
                  dimension=D, N=N, dt=cfg["dt"], seed=args.seed, random_starts=args.random_starts,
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
