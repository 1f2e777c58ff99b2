"""sweep_optima.py: how often `plan sweep --warm-start neighbour` lands in another local optimum
than a cold start, point by point (BENCHMARKS.md section (ix); run by bench/plan_sweep.sh).

Usage: python3 bench/sweep_optima.py COLD_DIR WARM_DIR BASE_CONFIG OUT.csv  > summary.md

COLD_DIR and WARM_DIR are two `plan sweep` output directories of the same spec (results.csv and
trajectories/). Per point it compares the cost, the largest |difference| of px and py over the
knots, and the side the path passes the first obstacle on: the path (linear between knots) is
followed to where it first crosses the obstacle's centre x; "above" when py there is above the
centre y, else "below". Standard library only.
"""

import csv
import os
import sys
import tomllib


def trajectory(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return [(float(r["px"]), float(r["py"])) for r in csv.DictReader(f)]


def side(points, cx, cy):
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        if (x0 - cx) * (x1 - cx) <= 0 and x0 != x1:
            y = y0 + (y1 - y0) * (cx - x0) / (x1 - x0)
            return "above" if y > cy else "below"
    return "none"


def main():
    cold_dir, warm_dir, base, out = sys.argv[1:5]
    config = tomllib.load(open(base, "rb"))
    box = config["obstacles"][0]
    cx = (box["min"][0] + box["max"][0]) / 2
    cy = (box["min"][1] + box["max"][1]) / 2
    cold = list(csv.DictReader(open(os.path.join(cold_dir, "results.csv"))))
    warm = list(csv.DictReader(open(os.path.join(warm_dir, "results.csv"))))
    assert len(cold) == len(warm), "the two sweeps have different point counts"
    rows = []
    for c, w in zip(cold, warm):
        assert c["point"] == w["point"]
        p = int(c["point"])
        name = os.path.join(f"{p // 1000:03d}", f"{p:06d}.csv")  # trajectories/KKK/NNNNNN.csv
        tc = trajectory(os.path.join(cold_dir, "trajectories", name))
        tw = trajectory(os.path.join(warm_dir, "trajectories", name))
        dpx = dpy = ""
        if tc is not None and tw is not None:
            dpx = max(abs(a[0] - b[0]) for a, b in zip(tc, tw))
            dpy = max(abs(a[1] - b[1]) for a, b in zip(tc, tw))
        cost_c, cost_w = float(c["cost"]), float(w["cost"])
        rows.append({
            "point": c["point"],
            "goal.position": c["goal.position"],
            "weights.obstacle": c["weights.obstacle"],
            "start": w["start"],
            "warm_from": w["warm_from"],
            "cold_status": c["status"],
            "warm_status": w["status"],
            "cold_iterations": c["iterations"],
            "warm_iterations": w["iterations"],
            "cold_cost": c["cost"],
            "warm_cost": w["cost"],
            "cost_diff": repr(cost_w - cost_c),
            "max_abs_px_diff": repr(dpx) if dpx != "" else "",
            "max_abs_py_diff": repr(dpy) if dpy != "" else "",
            "cold_side": side(tc, cx, cy) if tc else "",
            "warm_side": side(tw, cx, cy) if tw else "",
            "cold_collision_free": c["collision_free"],
            "warm_collision_free": w["collision_free"],
            "same_bytes": "yes" if tc is not None and tw is not None and
            open(os.path.join(cold_dir, "trajectories", name), "rb").read() ==
            open(os.path.join(warm_dir, "trajectories", name), "rb").read() else "no",
        })
    with open(out, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)

    def count(pred, among):
        return sum(1 for r in among if pred(r))

    warm_rows = [r for r in rows if r["start"] == "warm"]
    cold_rows = [r for r in rows if r["start"] == "cold"]
    both = [r for r in warm_rows if r["max_abs_px_diff"] != ""]
    far = lambda r: max(float(r["max_abs_px_diff"]), float(r["max_abs_py_diff"])) > 1e-3
    rel = lambda r: abs(float(r["cost_diff"])) / max(abs(float(r["cold_cost"])), 1e-300)
    print(f"Points: {len(rows)}; started warm {len(warm_rows)}, cold {len(cold_rows)} "
          f"(cold-started points byte-identical to the cold sweep: {count(lambda r: r['same_bytes'] == 'yes', cold_rows)}/{len(cold_rows)}).")
    print()
    print("Of the warm-started points:")
    print()
    print("| measure | points |")
    print("|---|---:|")
    print(f"| converged cold / warm | {count(lambda r: r['cold_status'] == 'optimal', warm_rows)} / {count(lambda r: r['warm_status'] == 'optimal', warm_rows)} |")
    print(f"| trajectory byte-identical to the cold one | {count(lambda r: r['same_bytes'] == 'yes', warm_rows)} |")
    print(f"| max \\|px\\| or \\|py\\| difference > 1e-3 m (another optimum) | **{count(far, both)}** |")
    print(f"| ... of those, on the other side of the obstacle | **{count(lambda r: far(r) and r['cold_side'] != r['warm_side'], both)}** |")
    print(f"| ... of those, on the same side (another optimum on the same side) | {count(lambda r: far(r) and r['cold_side'] == r['warm_side'], both)} |")
    print(f"| other side of the obstacle (any difference) | {count(lambda r: r['cold_side'] != r['warm_side'], both)} |")
    print(f"| max position difference in (1e-6, 1e-3] m (the same optimum, solver tolerance) | {count(lambda r: not far(r) and max(float(r['max_abs_px_diff']), float(r['max_abs_py_diff'])) > 1e-6, both)} |")
    print(f"| max position difference <= 1e-6 m | {count(lambda r: max(float(r['max_abs_px_diff']), float(r['max_abs_py_diff'])) <= 1e-6, both)} |")
    print(f"| relative cost difference > 1e-6 | {count(lambda r: rel(r) > 1e-6, warm_rows)} |")
    print(f"| ... warm cost lower by > 1e-6 relative | {count(lambda r: rel(r) > 1e-6 and float(r['cost_diff']) < 0, warm_rows)} |")
    print(f"| ... warm cost higher by > 1e-6 relative | {count(lambda r: rel(r) > 1e-6 and float(r['cost_diff']) > 0, warm_rows)} |")
    print(f"| collision-free cold / warm | {count(lambda r: r['cold_collision_free'] == 'true', warm_rows)} / {count(lambda r: r['warm_collision_free'] == 'true', warm_rows)} |")
    ci = sum(int(r["cold_iterations"]) for r in warm_rows)
    wi = sum(int(r["warm_iterations"]) for r in warm_rows)
    print()
    print(f"Ipopt iterations over the warm-started points: cold {ci}, warm {wi} ({wi / max(ci, 1):.2f}x).")
    sides = {}
    for r in rows:
        sides[r["cold_side"]] = sides.get(r["cold_side"], 0) + 1
    print(f"Cold sides over all points: {', '.join(f'{k} {v}' for k, v in sorted(sides.items()))}.")
    others = [r for r in both if far(r)]
    if others:
        print()
        print("The warm-started points in another optimum (first 15):")
        print()
        print("| point | goal | weight | from | cold cost | warm cost | cold side | warm side | max \\|dpx\\| | max \\|dpy\\| |")
        print("|---:|---|---:|---:|---:|---:|---|---|---:|---:|")
        for r in others[:15]:
            print(f"| {r['point']} | {r['goal.position']} | {r['weights.obstacle']} | {r['warm_from']} | "
                  f"{float(r['cold_cost']):.6f} | {float(r['warm_cost']):.6f} | {r['cold_side']} | {r['warm_side']} | "
                  f"{float(r['max_abs_px_diff']):.3g} | {float(r['max_abs_py_diff']):.3g} |")


if __name__ == "__main__":
    main()
