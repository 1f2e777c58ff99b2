#!/usr/bin/env python3
"""casadi_jerk.py: the jerk-input model (model.input = "jerk") in CasADi, written independently
of plan: the triple integrator p''' = u per axis with the exact zero-order hold
(p+ = p + v dt + a dt^2/2 + u dt^3/6, v+ = v + a dt + u dt^2/2, a+ = a + u dt),

  min  w_u sum |u_k|^2 + w_s sum |u_{k+1} - u_k|^2 + w_t |x_N - x_goal|^2
       + w_o sum_{k=1}^{N} sum_obstacles P(p_k)
  s.t. x_0 = start (p, v, a = 0), dynamics, |u_k,i| <= max_jerk_i, |a_k,i| <= max_accel_i
       (k = 1..N: the acceleration is linear between knots), a_N = goal acceleration (0),

x = (p, v, a), P and sp as bench/casadi_ref.py (the seed's softplus box penalty, knots only),
from the seed's bang-bang guess lifted as plan lifts it (positions and velocities of X_k = x_0,
a_k = the bang-bang acceleration of step k (0 at k = 0, the goal's at N), u_k = (a_{k+1} - a_k)/dt
clipped to max_jerk). 2D, penalty.samples_per_step = 1, no other limits.

Usage: casadi_jerk.py CONFIG.toml --csv OUT.csv   (writes k,t,px,py,vx,vy,ax,ay,jx,jy at 12
significant digits, the last row without the control, and prints the cost on stderr)."""
import sys
import tomllib

import casadi as ca
import numpy as np


def main():
    config, out = sys.argv[1], sys.argv[sys.argv.index("--csv") + 1]
    c = tomllib.load(open(config, "rb"))
    assert c["model"]["input"] == "jerk"
    n, dt = c["horizon"]["steps"], c["horizon"]["dt"]
    p0, pg = np.array(c["start"]["position"], float), np.array(c["goal"]["position"], float)
    lim = c["limits"]
    amax = np.full(2, float(lim["max_accel"])) if np.isscalar(lim["max_accel"]) else np.array(lim["max_accel"], float)
    jmax = np.full(2, float(lim["max_jerk"])) if np.isscalar(lim["max_jerk"]) else np.array(lim["max_jerk"], float)
    w = c["weights"]
    alpha = c.get("penalty", {}).get("alpha", 10.0)
    boxes = [(np.array(o["min"], float), np.array(o["max"], float)) for o in c.get("obstacles", [])]
    guess_a = np.array(c.get("initial_guess", {}).get("accel", [0.5 * a for a in amax]), float)

    opti = ca.Opti()
    X = opti.variable(6, n + 1)  # px, py, vx, vy, ax, ay
    U = opti.variable(2, n)
    sp = lambda z: ca.log(1 + ca.exp(alpha * z)) / alpha
    cost = 0
    for k in range(n):
        cost += w["control"] * ca.sumsqr(U[:, k])
        if k + 1 < n:
            cost += w["smoothness"] * ca.sumsqr(U[:, k + 1] - U[:, k])
    goal = ca.DM([pg[0], pg[1], 0, 0, 0, 0])
    cost += w["terminal"] * ca.sumsqr(X[:, n] - goal)
    for k in range(1, n + 1):
        for lo, hi in boxes:
            px, py = X[0, k], X[1, k]
            cost += w["obstacle"] * sp(px - lo[0]) * sp(hi[0] - px) * sp(py - lo[1]) * sp(hi[1] - py)
    opti.minimize(cost)
    opti.subject_to(X[:, 0] == ca.DM([p0[0], p0[1], 0, 0, 0, 0]))
    for k in range(n):
        p, v, a, u = X[0:2, k], X[2:4, k], X[4:6, k], U[:, k]
        opti.subject_to(X[0:2, k + 1] == p + v * dt + a * dt**2 / 2 + u * dt**3 / 6)
        opti.subject_to(X[2:4, k + 1] == v + a * dt + u * dt**2 / 2)
        opti.subject_to(X[4:6, k + 1] == a + u * dt)
        opti.subject_to(opti.bounded(-jmax, U[:, k], jmax))
        opti.subject_to(opti.bounded(-amax, X[4:6, k + 1], amax))
    opti.subject_to(X[4:6, n] == 0)
    # The lifted bang-bang guess.
    s = np.where(pg >= p0, 1.0, -1.0)
    acc = [s * guess_a if k < n // 2 else -s * guess_a for k in range(n)]
    a_at = lambda k: np.zeros(2) if k in (0, n) else acc[k]
    xg = np.zeros((6, n + 1))
    for k in range(n + 1):
        xg[0:2, k] = p0
        xg[4:6, k] = a_at(k)
    ug = np.array([np.clip((a_at(k + 1) - a_at(k)) / dt, -jmax, jmax) for k in range(n)]).T
    opti.set_initial(X, xg)
    opti.set_initial(U, ug)
    opti.solver("ipopt", {"print_time": False}, {"tol": c["solver"]["tol"], "max_iter": c["solver"]["max_iter"],
                                                 "print_level": 0, "sb": "yes"})
    sol = opti.solve()
    x, u = sol.value(X), sol.value(U)
    fmt = lambda v: f"{v:.12g}"
    with open(out, "w") as f:
        f.write("k,t,px,py,vx,vy,ax,ay,jx,jy\n")
        for k in range(n + 1):
            ctrl = [fmt(u[0, k]), fmt(u[1, k])] if k < n else ["", ""]
            f.write(",".join([str(k), fmt(k * dt)] + [fmt(x[i, k]) for i in range(6)] + ctrl) + "\n")
    print(f'{{"status": "{sol.stats()["return_status"]}", "iterations": {sol.stats()["iter_count"]}, "cost": {sol.value(cost)!r}}}',
          file=sys.stderr)


if __name__ == "__main__":
    main()
