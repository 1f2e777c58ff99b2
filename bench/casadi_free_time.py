#!/usr/bin/env python3
"""casadi_free_time.py: plan's free-time waypoint tour (issue 22) written independently in CasADi.

The formulation of docs/config.md's `horizon.free_time` for a config with per-step weights, no
obstacles and every waypoint's `step` given: one interval length h_s per segment between the
start, the waypoints' knots and the goal; x_{k+1} = A(h)x_k + B(h)u_k (the exact zero-order hold of
the double integrator); the waypoints' positions (and velocities) and the goal (goal.hard) as
equality constraints; |u_i| <= max_accel_i, |v_k,i| <= max_velocity_i at k = 1..N; h_s >= 1e-6,
min_duration <= sum_s n_s h_s <= max_duration; J = w_u sum|u_k|^2 + w_s sum|u_k - u_{k-1}|^2 +
w_T sum_k h_k. Solved by CasADi's Ipopt from the straight tour at the first guess dt; writes
plan's CSV (k,t,px,py,vx,vy,ax,ay; t the real time) and prints a JSON line with the cost, the
duration and the solve time.

  bench/.venv/bin/python bench/casadi_free_time.py CONFIG.toml --csv OUT.csv
  bench/.venv/bin/python bench/casadi_free_time.py --tour K [--seed S] --write-config C.toml --csv OUT.csv
    (a random tour of K waypoints, its config written for plan too: the benchmark's problems)
"""

import argparse
import json
import sys
import time
import tomllib

import casadi as ca
import numpy as np


def fail(message):
    print(f"casadi_free_time.py: {message}", file=sys.stderr)
    sys.exit(2)


def load(path):
    with open(path, "rb") as f:
        c = tomllib.load(f)
    hz, w, lim = c["horizon"], c["weights"], c["limits"]
    if not hz.get("free_time") or c.get("obstacles") or w.get("scale", "per-step") != "per-step":
        fail(f"{path}: models free time with per-step weights and no obstacles only")
    if not c["goal"].get("hard"):
        fail(f"{path}: models goal.hard = true only")
    D = len(c["start"]["position"])
    per_axis = lambda v: [float(v)] * D if not isinstance(v, list) else [float(x) for x in v]
    wps = c.get("waypoints", [])
    if any("step" not in p for p in wps):
        fail(f"{path}: every waypoint needs its step")
    return dict(
        D=D, N=int(hz["steps"]), dt=float(hz["dt"]),
        tmin=float(hz.get("min_duration", 0.0)), tmax=float(hz.get("max_duration", np.inf)),
        x0=c["start"]["position"] + c["start"].get("velocity", [0.0] * D),
        xg=c["goal"]["position"] + c["goal"].get("velocity", [0.0] * D),
        amax=per_axis(lim["max_accel"]), vmax=per_axis(lim["max_velocity"]) if "max_velocity" in lim else None,
        wu=float(w["control"]), ws=float(w["smoothness"]), wT=float(w.get("time", 0.0)),
        waypoints=[(int(p["step"]), p["position"], p.get("velocity")) for p in wps],
        tol=float(c.get("solver", {}).get("tol", 1e-8)),
    )


def random_tour(K, seed, D=2):
    """K waypoints on a random walk of 1.5-4 m legs, 6 knots per leg, |a| <= 3, |v| <= 2.5."""
    rng = np.random.default_rng(seed)
    per_leg = 6
    points, p = [], np.zeros(D)
    for _ in range(K + 1):
        step = rng.normal(size=D)
        p = p + step / np.linalg.norm(step) * rng.uniform(1.5, 4.0)
        points.append(p.copy())
    N = per_leg * (K + 1)
    vec = lambda v: "[" + ", ".join(f"{x:.6f}" for x in v) + "]"
    text = (f"[horizon]\nsteps = {N}\ndt = 0.3\nfree_time = true\n[start]\nposition = {vec(np.zeros(D))}\n"
            f"[goal]\nposition = {vec(points[-1])}\nhard = true\n[limits]\nmax_accel = 3.0\nmax_velocity = 2.5\n"
            f"[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 0.0\nobstacle = 0.0\ntime = 1.0\n")
    for i, q in enumerate(points[:-1]):
        text += f"[[waypoints]]\nposition = {vec(q)}\nstep = {per_leg * (i + 1)}\n"
    return text


def solve(cfg):
    D, N = cfg["D"], cfg["N"]
    knots = [0] + [s for s, _, _ in cfg["waypoints"]] + [N]
    segs = len(knots) - 1
    seg_of = [s for s in range(segs) for _ in range(knots[s + 1] - knots[s])]
    opti = ca.Opti()
    X, U, H = opti.variable(N + 1, 2 * D), opti.variable(N, D), opti.variable(segs)
    I, O = np.eye(D), np.zeros((D, D))
    opti.subject_to(X[0, :].T == np.array(cfg["x0"]))
    for k in range(N):
        h = H[seg_of[k]]
        A = ca.vertcat(ca.horzcat(I, h * I), ca.horzcat(O, I))
        B = ca.vertcat(0.5 * h**2 * I, h * I)
        opti.subject_to(X[k + 1, :].T == A @ X[k, :].T + B @ U[k, :].T)
    for step, p, v in cfg["waypoints"]:
        opti.subject_to(X[step, :D].T == np.array(p, dtype=float))
        if v is not None:
            opti.subject_to(X[step, D:].T == np.array(v, dtype=float))
    opti.subject_to(X[N, :].T == np.array(cfg["xg"], dtype=float))
    for i in range(D):
        opti.subject_to(opti.bounded(-cfg["amax"][i], U[:, i], cfg["amax"][i]))
        if cfg["vmax"] is not None:
            opti.subject_to(opti.bounded(-cfg["vmax"][i], X[1:, D + i], cfg["vmax"][i]))
    opti.subject_to(H >= 1e-6)
    total = sum((knots[s + 1] - knots[s]) * H[s] for s in range(segs))
    opti.subject_to(opti.bounded(cfg["tmin"], total, cfg["tmax"] if np.isfinite(cfg["tmax"]) else 1e19))
    J = cfg["wu"] * ca.sumsqr(U) + cfg["ws"] * ca.sumsqr(U[1:, :] - U[:-1, :]) + cfg["wT"] * total
    opti.minimize(J)
    # The straight tour at the first guess: positions along each leg, its mean velocity, u = 0.
    fixed = [(0, np.array(cfg["x0"][:D], dtype=float))]
    fixed += [(s, np.array(p, dtype=float)) for s, p, _ in cfg["waypoints"]]
    fixed += [(N, np.array(cfg["xg"][:D], dtype=float))]
    Xi = np.zeros((N + 1, 2 * D))
    for (a, pa), (b, pb) in zip(fixed, fixed[1:]):
        for k in range(a, b + 1):
            Xi[k, :D] = pa + (pb - pa) * (k - a) / (b - a)
    opti.set_initial(X, Xi)
    opti.set_initial(U, np.zeros((N, D)))
    opti.set_initial(H, cfg["dt"] * np.ones(segs))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": cfg["tol"], "max_iter": 3000})
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        status = "optimal"
    except RuntimeError:
        sol, status = opti.debug, "failed"
    seconds = time.perf_counter() - t0
    Xs, Us, Hs = np.array(sol.value(X)), np.array(sol.value(U)).reshape(N, D), np.atleast_1d(sol.value(H))
    lengths = [float(Hs[seg_of[k]]) for k in range(N)]
    return dict(X=Xs, U=Us, lengths=lengths, status=status, seconds=seconds, cost=float(sol.value(J)),
                duration=float(sum(lengths)), iterations=int(sol.stats()["iter_count"]))


def write_csv(path, D, r):
    axes = "xyz"[:D]
    with open(path, "w") as f:
        f.write("k,t," + ",".join(f"p{a}" for a in axes) + "," + ",".join(f"v{a}" for a in axes) + ","
                + ",".join(f"a{a}" for a in axes) + "\n")
        t = 0.0
        for k in range(len(r["X"])):
            u = r["U"][k] if k < len(r["U"]) else None
            cells = [str(k), repr(t)] + [repr(float(x)) for x in r["X"][k]]
            cells += [repr(float(x)) for x in u] if u is not None else [""] * D
            f.write(",".join(cells) + "\n")
            if k < len(r["lengths"]):
                t += r["lengths"][k]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?")
    ap.add_argument("--tour", type=int, help="a random tour of this many waypoints instead of CONFIG")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write-config", help="with --tour: write its config here (for plan)")
    ap.add_argument("--csv")
    args = ap.parse_args()
    if args.tour is not None:
        text = random_tour(args.tour, args.seed)
        path = args.write_config or "/dev/null"
        with open(path, "w") as f:
            f.write(text)
        cfg = load(args.write_config) if args.write_config else fail("--tour needs --write-config")
    elif args.config:
        cfg = load(args.config)
    else:
        fail("give CONFIG or --tour K")
    r = solve(cfg)
    if args.csv:
        write_csv(args.csv, cfg["D"], r)
    vmax = max(abs(float(v)) for v in r["X"][1:, cfg["D"]:].flatten())
    amax = max(abs(float(a)) for a in r["U"].flatten())
    print(json.dumps({"status": r["status"], "cost": r["cost"], "duration": r["duration"],
                      "iterations": r["iterations"], "solve_seconds": r["seconds"],
                      "max_abs_velocity": vmax, "max_abs_accel": amax}))


if __name__ == "__main__":
    main()
