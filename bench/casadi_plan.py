#!/usr/bin/env python3
"""casadi_plan.py: benchmark peer, the seed trajectory NLP written the way a CasADi user would (Opti stack, multiple shooting).

Usage: casadi_plan.py CONFIG.toml [--out FILE.csv]

Reads a planner TOML config (horizon, start, goal, limits, weights, [[obstacles]],
penalty, initial_guess, solver), builds the multiple-shooting NLP with CasADi's Opti
stack, solves it with Ipopt (tol/max_iter from the config, sb=yes, print_level 0),
writes the trajectory CSV (k,t,px,py,vx,vy,ax,ay; %.17g; last row has no control)
and prints one result line to stderr with the build, solve and write times.
Exit status 0 on a successful solve, 1 otherwise.
"""
import argparse
import math
import sys
import time

T_START = time.perf_counter()

import tomllib  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

T_IMPORTED = time.perf_counter()


def pair(v, what):
    """A scalar means the same value on both axes; a list must have two entries."""
    if isinstance(v, (int, float)):
        return [float(v), float(v)]
    if isinstance(v, list) and len(v) == 2:
        return [float(v[0]), float(v[1])]
    raise SystemExit(f"casadi_plan: {what} must be a number or a 2-element list, got {v!r}")


def load_config(path):
    with open(path, "rb") as f:
        c = tomllib.load(f)
    hz, st, gl, w = c["horizon"], c["start"], c["goal"], c["weights"]
    return dict(
        N=int(hz["steps"]),
        dt=float(hz["dt"]),
        x0=pair(st["position"], "start.position") + pair(st.get("velocity", 0.0), "start.velocity"),
        xg=pair(gl["position"], "goal.position") + pair(gl.get("velocity", 0.0), "goal.velocity"),
        amax=pair(c["limits"]["max_accel"], "limits.max_accel"),
        wu=float(w["control"]),
        ws=float(w["smoothness"]),
        wt=float(w["terminal"]),
        wo=float(w["obstacle"]),
        obstacles=[(pair(o["min"], "obstacles.min"), pair(o["max"], "obstacles.max"))
                   for o in c.get("obstacles", [])],
        alpha=float(c.get("penalty", {}).get("alpha", 10.0)),
        guess=pair(c.get("initial_guess", {}).get("accel", 1.5), "initial_guess.accel"),
        max_iter=int(c.get("solver", {}).get("max_iter", 1000)),
        tol=float(c.get("solver", {}).get("tol", 1e-8)),
    )


def softplus(z, alpha):
    # ln(1 + e^{alpha z}) / alpha, written so that exp never overflows
    t = alpha * z
    return (ca.fmax(t, 0) + ca.log1p(ca.exp(-ca.fabs(t)))) / alpha


def build(cfg):
    N, dt = cfg["N"], cfg["dt"]
    A = ca.DM([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]])
    B = ca.DM([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
    x0, xg = ca.DM(cfg["x0"]), ca.DM(cfg["xg"])

    opti = ca.Opti()
    X = opti.variable(4, N + 1)  # column k is x_k
    U = opti.variable(2, N)      # column k is u_k

    opti.subject_to(X[:, 0] == x0)
    for k in range(N):
        opti.subject_to(X[:, k + 1] == A @ X[:, k] + B @ U[:, k])
    for c in range(2):
        opti.subject_to(opti.bounded(-cfg["amax"][c], U[c, :], cfg["amax"][c]))

    a = cfg["alpha"]
    penalty = 0
    for k in range(1, N + 1):
        px, py = X[0, k], X[1, k]
        for (xmin, ymin), (xmax, ymax) in cfg["obstacles"]:
            penalty += (softplus(px - xmin, a) * softplus(xmax - px, a)
                        * softplus(py - ymin, a) * softplus(ymax - py, a))
    dU = U[:, 1:] - U[:, :-1]
    J = (cfg["wu"] * ca.sumsqr(U) + cfg["ws"] * ca.sumsqr(dU)
         + cfg["wt"] * ca.sumsqr(X[:, N] - xg) + cfg["wo"] * penalty)
    opti.minimize(J)

    # initial guess: X = 0, U = +g on the first half (k < N/2), -g on the rest
    g = np.array(cfg["guess"]).reshape(2, 1)
    half = N // 2
    ug = np.hstack([np.repeat(g, half, axis=1), np.repeat(-g, N - half, axis=1)])
    opti.set_initial(X, np.zeros((4, N + 1)))
    opti.set_initial(U, ug)

    opti.solver("ipopt", {"print_time": False},
                {"tol": cfg["tol"], "max_iter": cfg["max_iter"], "print_level": 0,
                 "sb": "yes", "option_file_name": ""})
    return opti, X, U, J


def write_csv(path, cfg, Xv, Uv):
    N, dt = cfg["N"], cfg["dt"]
    lines = ["k,t,px,py,vx,vy,ax,ay"]
    for k in range(N + 1):
        row = [str(k), "%.17g" % (k * dt)] + ["%.17g" % Xv[i, k] for i in range(4)]
        row += ["%.17g" % Uv[0, k], "%.17g" % Uv[1, k]] if k < N else ["", ""]
        lines.append(",".join(row))
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--out", help="trajectory CSV to write")
    args = ap.parse_args()

    cfg = load_config(args.config)
    t0 = time.perf_counter()
    opti, X, U, J = build(cfg)
    t1 = time.perf_counter()
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol = opti.debug
        ok = False
    t2 = time.perf_counter()
    stats = opti.stats()
    Xv = np.asarray(sol.value(X)).reshape(4, cfg["N"] + 1)
    Uv = np.asarray(sol.value(U)).reshape(2, cfg["N"])
    cost = float(sol.value(J))
    if args.out:
        write_csv(args.out, cfg, Xv, Uv)
    t3 = time.perf_counter()
    terr = math.hypot(Xv[0, -1] - cfg["xg"][0], Xv[1, -1] - cfg["xg"][1])
    print("status=%s iterations=%d cost=%.15g terminal_position_error=%.6g "
          "import_s=%.6f build_s=%.6f solve_s=%.6f write_s=%.6f total_s=%.6f N=%d dt=%g"
          % (stats["return_status"], stats["iter_count"], cost, terr,
             T_IMPORTED - T_START, t1 - t0, t2 - t1, t3 - t2, t3 - T_START, cfg["N"], cfg["dt"]),
          file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
