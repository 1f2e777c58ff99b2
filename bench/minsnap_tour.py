#!/usr/bin/env python3
"""minsnap_tour.py: the minimum-snap generator a lab would otherwise use (the `minsnap-trajectories`
pip package, Bry & Roy's closed form, degree 7) on a plan tour config: the legs' times allocated
the usual way, each leg's rest-to-rest bang-coast-bang time of its length under max_velocity and
max_accel, then the whole trajectory slowed uniformly (v scales by 1/s, a by 1/s^2) until the
sampled per-axis |v| and |a| hold the limits. Prints a JSON line: the generation time, the
duration before and after the slow-down, and the largest |v|, |a| of the first allocation."""

import json
import sys
import time
import tomllib

import numpy as np
import minsnap_trajectories as ms


def bang_coast_bang(d, v, a):
    return d / v + v / a if d >= v * v / a else 2.0 * np.sqrt(d / a)


def main():
    with open(sys.argv[1], "rb") as f:
        c = tomllib.load(f)
    D = len(c["start"]["position"])
    vmax, amax = float(c["limits"]["max_velocity"]), float(c["limits"]["max_accel"])
    points = [np.array(c["start"]["position"], float)]
    points += [np.array(w["position"], float) for w in c.get("waypoints", [])]
    points += [np.array(c["goal"]["position"], float)]
    t0 = time.perf_counter()
    times = [0.0]
    for a, b in zip(points, points[1:]):
        times.append(times[-1] + bang_coast_bang(np.linalg.norm(b - a), vmax, amax))
    refs = [ms.Waypoint(time=t, position=p) for t, p in zip(times, points)]
    refs[0] = ms.Waypoint(time=0.0, position=points[0], velocity=np.zeros(D), acceleration=np.zeros(D))
    refs[-1] = ms.Waypoint(time=times[-1], position=points[-1], velocity=np.zeros(D), acceleration=np.zeros(D))
    polys = ms.generate_trajectory(refs, degree=7, idx_minimized_orders=4, num_continuous_orders=4)
    seconds = time.perf_counter() - t0
    t = np.linspace(0.0, times[-1], 20001)
    d = ms.compute_trajectory_derivatives(polys, t, 3)
    v, a = np.abs(d[1]).max(), np.abs(d[2]).max()
    s = max(1.0, v / vmax, np.sqrt(a / amax))
    print(json.dumps({"generate_seconds": seconds, "duration_allocated": times[-1], "max_abs_velocity": float(v),
                      "max_abs_accel": float(a), "slow_down": float(s), "duration_within_limits": times[-1] * s}))


if __name__ == "__main__":
    main()
