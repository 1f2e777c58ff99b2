//! `[map]` through the real binary (issue 23): a ROS map_server maze (PGM + YAML written here,
//! 0.1 m cells) planned with `"global"` and its exact clearance checked against the occupied
//! cells themselves; point clouds of pillars and a wall in every PLY and PCD encoding giving the
//! same boxes, which cover exactly the voxels of the points; bad map files refused with exit 2
//! and nothing written; and the greedy box cover of random grids and clouds exact (proptest).
//! Then "global" through maps: a corridor maze with a body, a grid forest of more boxes than its
//! old cap of 300, a pocket where the class search stops at its limit and still gives the
//! shortest route, and a forest from a point cloud in 3D, each checked against the cells.

use std::collections::{BTreeSet, HashMap, HashSet};

use crate::common::harness::*;
use crate::common::scenarios::{config, seed_text};

use proptest::prelude::*;

const CELL: f64 = 0.1;

/// The maze: an 8 m × 6 m room of 0.1 m cells with a wall round it and two inner walls that
/// leave a gap at the top of the first and at the bottom of the second, so the way from the
/// lower left to the upper right is an S. A cell is occupied when its centre is in a wall.
fn maze_walls() -> Vec<([f64; 2], [f64; 2])> {
    vec![
        ([0.0, 0.0], [8.0, 0.2]),
        ([0.0, 5.8], [8.0, 6.0]),
        ([0.0, 0.0], [0.2, 6.0]),
        ([7.8, 0.0], [8.0, 6.0]),
        ([2.5, 0.0], [2.8, 4.2]),
        ([5.2, 1.8], [5.5, 6.0]),
    ]
}

const MAZE: (usize, usize) = (80, 60);

/// The occupied cells (column, row from the bottom) of the maze.
fn maze_cells() -> BTreeSet<(usize, usize)> {
    let walls = maze_walls();
    let mut cells = BTreeSet::new();
    for j in 0..MAZE.1 {
        for i in 0..MAZE.0 {
            let c = [(i as f64 + 0.5) * CELL, (j as f64 + 0.5) * CELL];
            if walls.iter().any(|(lo, hi)| (0..2).all(|a| lo[a] < c[a] && c[a] < hi[a])) {
                cells.insert((i, j));
            }
        }
    }
    cells
}

/// A binary PGM of `cells` (0 occupied, 254 free), row 0 at the top as map_server reads it.
fn pgm(width: usize, height: usize, grey: impl Fn(usize, usize) -> u8) -> Vec<u8> {
    let mut bytes = format!("P5\n# written by the test\n{width} {height}\n255\n").into_bytes();
    for r in 0..height {
        for i in 0..width {
            bytes.push(grey(i, height - 1 - r));
        }
    }
    bytes
}

const MAZE_YAML: &str = "image: maze.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
                         occupied_thresh: 0.65\nfree_thresh: 0.196\n";

fn maze_config(extra: &str) -> String {
    format!(
        "[horizon]\nsteps = 60\ndt = 0.2\n\n[start]\nposition = [1.0, 1.0]\n\n[goal]\nposition = [7.0, 5.0]\n\n\
         [limits]\nmax_accel = 3.0\n\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\n\
         [penalty]\nalpha = 40.0\nsamples_per_step = 4\n\n[initial_guess]\nstrategy = \"global\"\n\n\
         [map]\nfile = \"maze.yaml\"\n{extra}"
    )
}

fn write_maze(sandbox: &Sandbox) {
    let cells = maze_cells();
    sandbox.write("maze.pgm", pgm(MAZE.0, MAZE.1, |i, j| if cells.contains(&(i, j)) { 0 } else { 254 }));
    sandbox.write("maze.yaml", MAZE_YAML);
}

/// Distance from p to the closed square of cell (i, j), negative inside (minus the depth).
fn cell_distance(p: [f64; 2], (i, j): (usize, usize)) -> f64 {
    let lo = [i as f64 * CELL, j as f64 * CELL];
    let hi = [lo[0] + CELL, lo[1] + CELL];
    let gap: Vec<f64> = (0..2).map(|a| (lo[a] - p[a]).max(p[a] - hi[a])).collect();
    if gap.iter().any(|&g| g > 0.0) {
        gap.iter().map(|g| g.max(0.0).powi(2)).sum::<f64>().sqrt()
    } else {
        gap.iter().fold(f64::NEG_INFINITY, |m, &g| m.max(g))
    }
}

/// The trajectory CSV's knots (px, py, vx, vy) and controls (ax, ay).
fn flight(csv: &str) -> (Vec<[f64; 4]>, Vec<[f64; 2]>) {
    let mut states = Vec::new();
    let mut controls = Vec::new();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let n = |i: usize| f[i].parse::<f64>().unwrap();
        states.push([n(2), n(3), n(4), n(5)]);
        if !f[6].is_empty() {
            controls.push([n(6), n(7)]);
        }
    }
    (states, controls)
}

#[test]
fn a_maze_from_an_occupancy_grid_is_planned_through_with_its_clearance_checked_against_the_cells() {
    let sandbox = Sandbox::new();
    write_maze(&sandbox);
    sandbox.write("maze.toml", maze_config(""));
    let run = sandbox.plan(&[
        "--config",
        "maze.toml",
        "--out",
        "maze.csv",
        "--summary",
        "maze.json",
        "--require-clearance",
        "0.05",
        "--require-goal",
    ]);
    run.expect_no_panic().expect_code(0);
    let summary = sandbox.json("maze.json");
    let cells = maze_cells();
    let map = &summary["map"];
    assert_eq!(map["kind"], "occupancy-grid");
    assert_eq!(map["cells_read"], (MAZE.0 * MAZE.1) as u64);
    assert_eq!(map["occupied_cells"], cells.len() as u64);
    assert_eq!(map["unknown_cells"], 0);
    // Six walls, merged greedily row by row: a handful of boxes, not a box per cell.
    let boxes = map["boxes"].as_u64().unwrap();
    assert!((6..=12).contains(&boxes), "{boxes} boxes for six walls");
    assert_eq!(summary["obstacle_clearance"].as_array().unwrap().len() as u64, boxes);
    // The exact path, sampled 100 times per interval, against every occupied cell.
    let (states, controls) = flight(&sandbox.read_string("maze.csv"));
    let dt = 0.2;
    let mut nearest = f64::INFINITY;
    for (k, u) in controls.iter().enumerate() {
        let x = states[k];
        for s in 0..=100 {
            let t = dt * s as f64 / 100.0;
            let p = [x[0] + x[2] * t + 0.5 * u[0] * t * t, x[1] + x[3] * t + 0.5 * u[1] * t * t];
            for &c in &cells {
                nearest = nearest.min(cell_distance(p, c));
            }
        }
    }
    let reported = summary["path_clearance"].as_f64().unwrap();
    assert!(nearest >= 0.05, "the path comes within {nearest} m of an occupied cell");
    // The boxes are the cells: the exact clearance is the sampled one, up to the sampling.
    assert!(nearest >= reported - 1e-9 && nearest - reported < 2e-3, "cells {nearest} m, summary {reported} m");
    // It went through the S: above the first wall's gap and below the second's.
    assert!(states.iter().any(|x| x[0] > 2.5 && x[0] < 2.8 && x[1] > 4.2));
    assert!(states.iter().any(|x| x[0] > 5.2 && x[0] < 5.5 && x[1] < 1.8));
}

#[test]
fn unknown_cells_are_occupied_unless_map_unknown_is_free() {
    let sandbox = Sandbox::new();
    // A 4 × 3 grid: one black cell, one grey 205 (unknown to map_server), the rest white.
    sandbox.write(
        "g.pgm",
        pgm(4, 3, |i, j| match (i, j) {
            (0, 0) => 0,
            (3, 2) => 205,
            _ => 254,
        }),
    );
    sandbox.write("g.yaml", "image: g.pgm\nresolution: 0.5\norigin: [20.0, 30.0, 0.0]\n");
    let text = seed_text() + "\n[map]\nfile = \"g.yaml\"\n";
    sandbox.write("g.toml", &text);
    let printed = |extra: &[&str]| {
        let mut args = vec!["--config", "g.toml", "--print-config"];
        args.extend(extra);
        let run = sandbox.plan(&args);
        run.expect_code(0);
        obstacles_of(&run.stdout_string())
    };
    let seed = ([3.5, 2.5], [6.2, 5.5]);
    let black = ([20.0, 30.0], [20.5, 30.5]);
    let grey = ([21.5, 31.0], [22.0, 31.5]);
    assert_eq!(printed(&[]), BTreeSet::from([key(&seed), key(&black), key(&grey)]));
    assert_eq!(printed(&["--set", "map.unknown=\"free\""]), BTreeSet::from([key(&seed), key(&black)]));
    // A crop keeps the cells whose centre lies in it.
    let cropped = printed(&["--set", "map.crop_min=[21.0, 30.9]", "--set", "map.crop_max=[22.0, 32.0]"]);
    assert_eq!(cropped, BTreeSet::from([key(&seed), key(&grey)]));
}

/// A box's corners as exact bit patterns, to compare sets of boxes.
fn key<const D: usize>(b: &([f64; D], [f64; D])) -> Vec<u64> {
    b.0.iter().chain(&b.1).map(|x| x.to_bits()).collect()
}

/// The `[[obstacles]]` of a `--print-config` text.
fn obstacles_of(text: &str) -> BTreeSet<Vec<u64>> {
    let table: toml::Table = text.parse().unwrap();
    let Some(list) = table.get("obstacles").and_then(|o| o.as_array()) else { return BTreeSet::new() };
    list.iter()
        .map(|o| {
            let v = |k: &str| -> Vec<f64> {
                o[k].as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_float().unwrap_or_else(|| x.as_integer().unwrap() as f64))
                    .collect()
            };
            v("min").into_iter().chain(v("max")).map(f64::to_bits).collect()
        })
        .collect()
}

/// Pillars and a wall as points, 4 per 0.1 m voxel (at its centre ± 0.02 m), away from the
/// plan's path.
fn forest_points() -> Vec<[f32; 3]> {
    let mut points = Vec::new();
    let mut block = |lo: [i32; 3], hi: [i32; 3]| {
        for i in lo[0]..hi[0] {
            for j in lo[1]..hi[1] {
                for k in lo[2]..hi[2] {
                    for (dx, dy) in [(-0.02, -0.02), (0.02, 0.01), (0.0, 0.02), (0.01, -0.01)] {
                        let c = |n: i32, d: f64| ((n as f64 + 0.5) * CELL + d) as f32;
                        points.push([c(i, dx), c(j, dy), c(k, 0.0)]);
                    }
                }
            }
        }
    };
    // Two pillars 0.3 m square and 2 m high, and a wall 3 m long.
    block([20, 20, 0], [23, 23, 20]);
    block([60, -30, 0], [63, -27, 20]);
    block([30, 40, 0], [60, 42, 15]);
    points
}

fn ply(format: &str, points: &[[f32; 3]]) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment pillars and a wall\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty uchar intensity\nend_header\n",
        points.len()
    )
    .into_bytes();
    for p in points {
        match format {
            "ascii" => out.extend(format!("{} {} {} 200\n", p[0], p[1], p[2]).bytes()),
            "binary_little_endian" => {
                p.iter().for_each(|x| out.extend(x.to_le_bytes()));
                out.push(200);
            }
            _ => {
                p.iter().for_each(|x| out.extend(x.to_be_bytes()));
                out.push(200);
            }
        }
    }
    out
}

fn pcd(data: &str, points: &[[f32; 3]]) -> Vec<u8> {
    let n = points.len();
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n\
         WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
    .into_bytes();
    match data {
        "ascii" => points.iter().for_each(|p| out.extend(format!("{} {} {}\n", p[0], p[1], p[2]).bytes())),
        "binary" => points.iter().for_each(|p| p.iter().for_each(|x| out.extend(x.to_le_bytes()))),
        _ => {
            // binary_compressed: the fields one after another, as LZF literal runs of ≤ 32 bytes.
            let columns: Vec<u8> = (0..3).flat_map(|a| points.iter().flat_map(move |p| p[a].to_le_bytes())).collect();
            let mut lzf = Vec::new();
            for chunk in columns.chunks(32) {
                lzf.push((chunk.len() - 1) as u8);
                lzf.extend(chunk);
            }
            out.extend((lzf.len() as u32).to_le_bytes());
            out.extend((columns.len() as u32).to_le_bytes());
            out.extend(lzf);
        }
    }
    out
}

fn cloud_config(file: &str) -> String {
    std::fs::read_to_string(config("pillar_3d")).unwrap().replace(
        "[[obstacles]]\nmin = [4.0, -1.0, 0.0]\nmax = [6.0, 1.0, 6.0]\n",
        &format!("[map]\nfile = \"{file}\"\nresolution = 0.1\n"),
    )
}

#[test]
fn ply_and_pcd_clouds_in_every_encoding_give_the_same_boxes_covering_exactly_the_voxels() {
    let sandbox = Sandbox::new();
    let points = forest_points();
    let files: Vec<(String, Vec<u8>)> = vec![
        ("a.ply".into(), ply("ascii", &points)),
        ("le.ply".into(), ply("binary_little_endian", &points)),
        ("be.ply".into(), ply("binary_big_endian", &points)),
        ("a.pcd".into(), pcd("ascii", &points)),
        ("b.pcd".into(), pcd("binary", &points)),
        ("c.pcd".into(), pcd("binary_compressed", &points)),
    ];
    let mut seen: Option<BTreeSet<Vec<u64>>> = None;
    for (name, bytes) in &files {
        sandbox.write(name, bytes);
        let config = format!("{name}.toml");
        sandbox.write(&config, cloud_config(name));
        let run = sandbox.plan(&["--config", config.as_str(), "--print-config"]);
        run.expect_no_panic().expect_code(0);
        let boxes = obstacles_of(&run.stdout_string());
        match &seen {
            None => seen = Some(boxes),
            Some(first) => assert_eq!(&boxes, first, "{name} gives other boxes"),
        }
    }
    let boxes: Vec<([f64; 3], [f64; 3])> = seen
        .unwrap()
        .iter()
        .map(|b| {
            let v: Vec<f64> = b.iter().map(|&x| f64::from_bits(x)).collect();
            ([v[0], v[1], v[2]], [v[3], v[4], v[5]])
        })
        .collect();
    // Two pillars and a wall: each a solid block of voxels, one box each.
    assert_eq!(boxes.len(), 3, "{boxes:?}");
    // The oracle: the voxels of the points, floor(p / 0.1), against the cells of the boxes.
    let voxels: HashSet<[i64; 3]> = points.iter().map(|p| p.map(|x| (f64::from(x) / CELL).floor() as i64)).collect();
    let mut covered: HashMap<[i64; 3], usize> = HashMap::new();
    for (lo, hi) in &boxes {
        let (l, h) = (lo.map(|x| (x / CELL).round() as i64), hi.map(|x| (x / CELL).round() as i64));
        for (a, (&x, &y)) in lo.iter().zip(hi).enumerate() {
            assert_eq!((x, y), (l[a] as f64 * CELL, h[a] as f64 * CELL), "a corner off the 0.1 m grid");
        }
        for i in l[0]..h[0] {
            for j in l[1]..h[1] {
                for k in l[2]..h[2] {
                    *covered.entry([i, j, k]).or_default() += 1;
                }
            }
        }
    }
    assert!(covered.values().all(|&n| n == 1), "boxes overlap");
    assert_eq!(covered.keys().copied().collect::<HashSet<_>>(), voxels, "the boxes are not the voxels");
    // And the summary of a solve says so.
    let run = sandbox.plan(&["--config", "b.pcd.toml", "--out", "b.csv", "--summary", "b.json"]);
    run.expect_no_panic().expect_code(0);
    let map = &sandbox.json("b.json")["map"];
    assert_eq!(
        (map["kind"].as_str(), map["points_read"].as_u64(), map["occupied_cells"].as_u64(), map["boxes"].as_u64()),
        (Some("point-cloud"), Some(points.len() as u64), Some(voxels.len() as u64), Some(3))
    );
}

/// Runs `config` expecting exit 2 with every `needles` on stderr and nothing written.
fn refused(sandbox: &Sandbox, config: &str, needles: &[&str]) {
    sandbox.write("out.csv", "previous\n");
    let before = sandbox.snapshot();
    let run = sandbox.plan(&["--config", config, "--out", "out.csv", "--summary", "s.json", "--plot", "p.svg"]);
    run.expect_no_panic().expect_code(2);
    for n in needles {
        run.expect_stderr_contains(n);
    }
    assert_eq!(sandbox.snapshot(), before, "a refused run changed the directory");
}

#[test]
fn bad_map_files_are_exit_2_naming_the_file_and_what_is_wrong_with_nothing_written() {
    let sandbox = Sandbox::new();
    write_maze(&sandbox);
    let full = sandbox.read("maze.pgm");
    let yaml = |image: &str, resolution: &str| {
        format!("image: {image}\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n")
    };
    let cases: Vec<(&str, Vec<u8>, String, Vec<&str>)> = vec![
        (
            "truncated.pgm",
            full[..full.len() - 100].to_vec(),
            yaml("truncated.pgm", "0.1"),
            vec!["truncated.pgm", "truncated"],
        ),
        (
            "corrupt.pgm",
            b"P5\n80 sixty\n255\n".to_vec(),
            yaml("corrupt.pgm", "0.1"),
            vec!["corrupt.pgm", "corrupt PGM header"],
        ),
        ("other.pgm", full.clone(), yaml("missing.pgm", "0.1"), vec!["missing.pgm", "cannot be read"]),
        ("zero.pgm", full.clone(), yaml("zero.pgm", "0"), vec!["resolution: 0", "> 0"]),
        ("negative.pgm", full.clone(), yaml("negative.pgm", "-0.1"), vec!["resolution: -0.1"]),
    ];
    for (i, (image, bytes, text, needles)) in cases.iter().enumerate() {
        sandbox.write(image, bytes);
        let name = format!("bad{i}.yaml");
        sandbox.write(&name, text);
        let config = format!("bad{i}.toml");
        sandbox.write(&config, maze_config("").replace("maze.yaml", &name));
        let mut all = vec!["map.file", name.as_str()];
        all.extend(needles);
        refused(&sandbox, &config, &all);
    }
    // A YAML that is not map_server's, and a map file that does not exist.
    sandbox.write("nested.yaml", "image: maze.pgm\nresolution: 0.1\norigin:\n  x: 0\n");
    sandbox.write("nested.toml", maze_config("").replace("maze.yaml", "nested.yaml"));
    refused(&sandbox, "nested.toml", &["nested.yaml", "nested YAML"]);
    sandbox.write("nofile.toml", maze_config("").replace("maze.yaml", "no_such.yaml"));
    refused(&sandbox, "nofile.toml", &["no_such.yaml", "cannot read it"]);
    // Dimensions: an occupancy grid in a 3D plan, a point cloud in a 2D one.
    sandbox.write("grid3d.toml", cloud_config("maze.yaml"));
    refused(&sandbox, "grid3d.toml", &["map.file", "maze.yaml", "2D occupancy grid", "3D plan"]);
    let points = forest_points();
    sandbox.write("f.ply", ply("binary_little_endian", &points));
    sandbox.write("cloud2d.toml", maze_config("").replace("maze.yaml", "f.ply"));
    refused(&sandbox, "cloud2d.toml", &["f.ply", "3D point cloud", "2D plan"]);
    // A cloud's voxel size: missing, zero, negative.
    sandbox.write("nores.toml", cloud_config("f.ply").replace("resolution = 0.1\n", ""));
    refused(&sandbox, "nores.toml", &["map.resolution", "is missing", "f.ply"]);
    for r in ["0", "-0.5"] {
        sandbox.write("res.toml", cloud_config("f.ply").replace("resolution = 0.1", &format!("resolution = {r}")));
        refused(&sandbox, "res.toml", &["map.resolution", "out of range"]);
    }
    // Truncated and corrupt clouds.
    let good = ply("binary_little_endian", &points);
    sandbox.write("short.ply", &good[..good.len() - 7]);
    sandbox.write("short.toml", cloud_config("short.ply"));
    refused(&sandbox, "short.toml", &["short.ply", "truncated", "vertices"]);
    let mut header = ply("ascii", &points[..2]);
    header.splice(0..3, b"plx".iter().copied());
    sandbox.write("head.ply", header);
    sandbox.write("head.toml", cloud_config("head.ply"));
    refused(&sandbox, "head.toml", &["head.ply", "corrupt PLY header"]);
    let good = pcd("binary", &points);
    sandbox.write("short.pcd", &good[..good.len() - 5]);
    sandbox.write("shortpcd.toml", cloud_config("short.pcd"));
    refused(&sandbox, "shortpcd.toml", &["short.pcd", "truncated"]);
    let text = String::from_utf8(pcd("ascii", &points[..3])).unwrap().replace("SIZE 4 4 4", "SIZE 4 4");
    sandbox.write("fields.pcd", text);
    sandbox.write("fields.toml", cloud_config("fields.pcd"));
    refused(&sandbox, "fields.toml", &["fields.pcd", "corrupt PCD header"]);
}

/// The cells of the boxes, each counted once per box that holds it.
fn cover<const D: usize>(boxes: &[plan::model::voxels::CellBox<D>]) -> HashMap<[i64; D], usize> {
    let mut covered = HashMap::new();
    for b in boxes {
        let mut c = b.lo;
        'cells: loop {
            *covered.entry(c).or_insert(0) += 1;
            for (a, x) in c.iter_mut().enumerate() {
                *x += 1;
                if *x < b.hi[a] {
                    continue 'cells;
                }
                *x = b.lo[a];
            }
            break;
        }
    }
    covered
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Random occupancy grids: the boxes cover every occupied cell exactly once and nothing else.
    #[test]
    fn merged_boxes_cover_exactly_the_occupied_cells_of_random_grids(
        width in 1usize..14, height in 1usize..14, bits in proptest::collection::vec(any::<bool>(), 196)
    ) {
        let occupied: HashSet<[i64; 2]> = (0..width * height)
            .filter(|&n| bits[n])
            .map(|n| [(n % width) as i64, (n / width) as i64])
            .collect();
        let boxes = plan::model::voxels::merge(occupied.iter().copied());
        let covered = cover(&boxes);
        prop_assert!(covered.values().all(|&n| n == 1));
        prop_assert_eq!(covered.keys().copied().collect::<HashSet<_>>(), occupied);
    }

    /// Random clouds: points in a 3 m cube at a random voxel size, voxelised by the test.
    #[test]
    fn merged_boxes_cover_exactly_the_voxels_of_random_clouds(
        points in proptest::collection::vec((-1.5f64..1.5, -1.5f64..1.5, -1.5f64..1.5), 0..300),
        resolution in 0.2f64..0.9
    ) {
        let voxels: HashSet<[i64; 3]> =
            points.iter().map(|&(x, y, z)| [x, y, z].map(|c| (c / resolution).floor() as i64)).collect();
        let boxes = plan::model::voxels::merge(voxels.iter().copied());
        let covered = cover(&boxes);
        prop_assert!(covered.values().all(|&n| n == 1));
        prop_assert_eq!(covered.keys().copied().collect::<HashSet<_>>(), voxels);
    }
}

/// The smallest distance over the exact path (constant acceleration per interval of `dt`,
/// sampled `per` times each) from the knots and controls of a trajectory CSV, to the closed
/// cubes of side `CELL` at `cells` (column, row, layer indices; `D` = 2 or 3).
fn nearest_cell<const D: usize>(csv: &str, dt: f64, per: usize, cells: &[[i64; D]]) -> f64 {
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| if f.is_empty() { f64::NAN } else { f.parse().unwrap() }).collect())
        .collect();
    let mut nearest = f64::INFINITY;
    for row in rows.iter().filter(|r| !r[2 + 2 * D].is_nan()) {
        let (p, v, a) = (&row[2..2 + D], &row[2 + D..2 + 2 * D], &row[2 + 2 * D..2 + 3 * D]);
        for s in 0..=per {
            let t = dt * s as f64 / per as f64;
            let x: Vec<f64> = (0..D).map(|i| p[i] + v[i] * t + 0.5 * a[i] * t * t).collect();
            for c in cells {
                let gap: Vec<f64> =
                    (0..D).map(|i| (c[i] as f64 * CELL - x[i]).max(x[i] - (c[i] + 1) as f64 * CELL).max(0.0)).collect();
                nearest = nearest.min(gap.iter().map(|g| g * g).sum::<f64>().sqrt());
            }
        }
    }
    nearest
}

/// The terminal position of a trajectory CSV (its last row's).
fn last_position<const D: usize>(csv: &str) -> Vec<f64> {
    let last = csv.lines().last().unwrap();
    last.split(',').skip(2).take(D).map(|f| f.parse().unwrap()).collect()
}

/// A serpentine of four inner walls in a 12 m × 9 m room of 0.1 m cells: the gaps alternate
/// top and bottom, so the way from the lower left to the upper right runs through five
/// corridors about 2 m wide.
fn corridor_cells() -> Vec<[i64; 2]> {
    let walls = [
        ([0.0, 0.0], [12.0, 0.2]),
        ([0.0, 8.8], [12.0, 9.0]),
        ([0.0, 0.0], [0.2, 9.0]),
        ([11.8, 0.0], [12.0, 9.0]),
        ([2.3, 0.0], [2.6, 7.4]),
        ([4.7, 1.6], [5.0, 9.0]),
        ([7.1, 0.0], [7.4, 7.4]),
        ([9.5, 1.6], [9.8, 9.0]),
    ];
    let mut cells = Vec::new();
    for j in 0..90 {
        for i in 0..120 {
            let c = [(i as f64 + 0.5) * CELL, (j as f64 + 0.5) * CELL];
            if walls.iter().any(|(lo, hi)| (0..2).all(|a| lo[a] < c[a] && c[a] < hi[a])) {
                cells.push([i, j]);
            }
        }
    }
    cells
}

/// A map_server PGM + YAML of `cells` in a `width` × `height` grid, origin (0, 0).
fn write_grid(sandbox: &Sandbox, name: &str, (width, height): (usize, usize), cells: &[[i64; 2]]) {
    let set: HashSet<[i64; 2]> = cells.iter().copied().collect();
    sandbox.write(
        &format!("{name}.pgm"),
        pgm(width, height, |i, j| if set.contains(&[i as i64, j as i64]) { 0 } else { 254 }),
    );
    sandbox.write(
        &format!("{name}.yaml"),
        format!("image: {name}.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"),
    );
}

#[test]
fn a_corridor_maze_is_flown_by_global_with_a_body_clear_of_every_occupied_cell() {
    let sandbox = Sandbox::new();
    let cells = corridor_cells();
    write_grid(&sandbox, "corridors", (120, 90), &cells);
    let radius = 0.15;
    sandbox.write(
        "corridors.toml",
        format!(
            "[horizon]\nsteps = 100\ndt = 0.2\n[start]\nposition = [1.2, 1.0]\n[goal]\nposition = [10.8, 8.0]\n\
             [limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
             [penalty]\nalpha = 50.0\nsamples_per_step = 4\n[initial_guess]\nstrategy = \"global\"\n\
             [vehicle]\nradius = {radius}\n[map]\nfile = \"corridors.yaml\"\n"
        ),
    );
    let run = sandbox.plan(&["--config", "corridors.toml", "--out", "c.csv", "--summary", "c.json", "--require-goal"]);
    run.expect_no_panic().expect_code(0);
    let summary = sandbox.json("c.json");
    assert_eq!(summary["route_search"]["connected"], true);
    assert_eq!(summary["map"]["occupied_cells"], cells.len() as u64);
    let csv = sandbox.read_string("c.csv");
    // The oracle: the body's centre against every occupied cell itself, on the exact path.
    let nearest = nearest_cell::<2>(&csv, 0.2, 50, &cells);
    assert!(nearest >= radius, "the body's centre comes within {nearest} m of an occupied cell (radius {radius} m)");
    let reported = summary["path_clearance"].as_f64().unwrap();
    assert!(
        (nearest - radius - reported).abs() < 2e-3,
        "cells {nearest} m − radius against the summary's {reported} m"
    );
    // Through every corridor, and at the goal.
    let end = last_position::<2>(&csv);
    assert!((end[0] - 10.8).hypot(end[1] - 8.0) < 0.05, "ends at {end:?}");
    let (states, _) = flight(&csv);
    for (x0, x1, above) in [(2.3, 2.6, true), (4.7, 5.0, false), (7.1, 7.4, true), (9.5, 9.8, false)] {
        assert!(
            states.iter().any(|x| x[0] > x0 && x[0] < x1 && if above { x[1] > 7.4 } else { x[1] < 1.6 }),
            "the wall at x = {x0} m was not passed through its gap"
        );
    }
}

/// The smallest distance from the polyline `waypoints` (sampled every 2 mm) to the closed
/// squares of side `CELL` at `cells`.
fn polyline_to_cells(waypoints: &[[f64; 2]], cells: &[[i64; 2]]) -> f64 {
    let mut nearest = f64::INFINITY;
    for w in waypoints.windows(2) {
        let n = ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) / 0.002).ceil().max(1.0) as usize;
        for s in 0..=n {
            let t = s as f64 / n as f64;
            let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
            for c in cells {
                let g = |a: usize| (c[a] as f64 * CELL - p[a]).max(p[a] - (c[a] + 1) as f64 * CELL).max(0.0);
                nearest = nearest.min(g(0).hypot(g(1)));
            }
        }
    }
    nearest
}

/// 480 trunks of 2 × 2 cells (0.2 m square) on a jittered 1 m lattice over 26 m × 22 m
/// (`bench/peer_maps.py`'s forest2d).
fn grid_forest_cells() -> Vec<[i64; 2]> {
    let mut cells = Vec::new();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = |n: u64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n) as i64
    };
    for gj in 0..20 {
        for gi in 0..24 {
            let (i, j) = (10 + gi * 10 + next(6), 10 + gj * 10 + next(6));
            cells.extend([[i, j], [i + 1, j], [i, j + 1], [i + 1, j + 1]]);
        }
    }
    cells
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage"]
fn global_flies_the_grid_forest_clear_of_every_trunk_for_the_body() {
    // The forest of the next test, solved: before `penalty.normalize` (on with a map) each
    // trunk's penalty was ~Π h² = 0.0016 of a unit box's, and every start's optimum cut 0.08 to
    // 0.11 m into the trunks' margin for the 0.1 m body (exit 0 with "it collides").
    let sandbox = Sandbox::new();
    let cells = grid_forest_cells();
    write_grid(&sandbox, "trees", (260, 220), &cells);
    sandbox.write(
        "trees.toml",
        "[horizon]\nsteps = 80\ndt = 0.2\n[start]\nposition = [0.5, 0.5]\n[goal]\nposition = [25.5, 21.5]\n\
         [limits]\nmax_accel = 4.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [penalty]\nalpha = 60.0\nsamples_per_step = 4\n[initial_guess]\nstrategy = \"global\"\n\
         [vehicle]\nradius = 0.1\n[map]\nfile = \"trees.yaml\"\n",
    );
    let run = sandbox.plan(&["--config", "trees.toml", "--out", "t.csv", "--summary", "t.json", "--require-goal"]);
    run.expect_no_panic().expect_code(0);
    assert!(!run.stderr.contains("collides"), "{}", run.stderr);
    let summary = sandbox.json("t.json");
    assert_eq!(summary["collision_free"], true);
    assert!(summary["warnings"].as_array().unwrap().is_empty(), "{}", summary["warnings"]);
    // The exact path (x + v t + a t²/2 from the CSV's knots and controls), 100 points per
    // interval, against every trunk's cells: the centre stays a body's radius away.
    let (states, controls) = flight(&sandbox.read_string("t.csv"));
    let dt = 0.2;
    let mut nearest = f64::INFINITY;
    for (k, u) in controls.iter().enumerate() {
        let x = states[k];
        for s in 0..=100 {
            let t = dt * s as f64 / 100.0;
            let p = [x[0] + x[2] * t + 0.5 * u[0] * t * t, x[1] + x[3] * t + 0.5 * u[1] * t * t];
            for c in &cells {
                nearest = nearest.min(cell_distance(p, (c[0] as usize, c[1] as usize)));
            }
        }
    }
    let reported = summary["path_clearance"].as_f64().unwrap();
    assert!(nearest - 0.1 >= 0.0, "the body comes within {} m of a trunk (inside)", nearest - 0.1);
    assert!(nearest - 0.1 >= reported - 1e-9, "cells {} m, summary {reported} m", nearest - 0.1);
    let last = states.last().unwrap();
    assert!((last[0] - 25.5).hypot(last[1] - 21.5) <= 0.05, "ends at {last:?}");
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage"]
fn global_finds_routes_through_a_grid_forest_of_more_boxes_than_its_old_cap_of_300() {
    // 480 trunks of 2 × 2 cells on a jittered lattice, one box each: before issue 23 "global"
    // refused more than 300 boxes, and its class search said "no route" on forests of 300.
    // The routes are pure geometry (solver.max_iter = 0: the search is what is tested here;
    // the solved paths through maps are the maze's and the 3D forest's tests).
    let sandbox = Sandbox::new();
    let cells = grid_forest_cells();
    write_grid(&sandbox, "trees", (260, 220), &cells);
    sandbox.write(
        "trees.toml",
        "[horizon]\nsteps = 80\ndt = 0.2\n[start]\nposition = [0.5, 0.5]\n[goal]\nposition = [25.5, 21.5]\n\
         [limits]\nmax_accel = 4.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [penalty]\nalpha = 60.0\n[initial_guess]\nstrategy = \"global\"\n[solver]\nmax_iter = 0\n\
         [vehicle]\nradius = 0.1\n[map]\nfile = \"trees.yaml\"\n",
    );
    let run = sandbox.plan(&["--config", "trees.toml", "--out", "t.csv", "--summary", "t.json"]);
    run.expect_no_panic();
    assert!(!run.stderr.clone().contains("no route"), "{}", run.stderr.clone());
    let summary = sandbox.json("t.json");
    assert_eq!(summary["map"]["boxes"], 480);
    assert_eq!(summary["route_search"]["connected"], true);
    assert!(summary["route_search"].get("capped").is_none(), "{}", summary["route_search"]);
    let routes = summary["routes"].as_array().unwrap();
    assert_eq!(routes.len(), 8, "{}", summary["route_search"]);
    let straight = (25.0f64).hypot(21.0);
    let mut last = 0.0;
    for r in routes {
        let waypoints: Vec<[f64; 2]> = r["waypoints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        assert_eq!((waypoints[0], *waypoints.last().unwrap()), ([0.5, 0.5], [25.5, 21.5]));
        let length: f64 = waypoints.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
        let reported = r["length"].as_f64().unwrap();
        assert!((length - reported).abs() < 1e-9 && reported >= last && reported >= straight, "{r}");
        last = reported;
        // Clear of every trunk's cells by the body's radius (the margin it was grown by), up to
        // the sampling and a corner's rounding.
        let nearest = polyline_to_cells(&waypoints, &cells);
        assert!(nearest >= 0.1 - 1e-9, "route {} comes within {nearest} m of a trunk's cell", r["route"]);
    }
}

#[test]
fn a_forest_from_a_point_cloud_is_flown_by_global_in_3d_clear_of_every_voxel() {
    let sandbox = Sandbox::new();
    // Trunks 0.3 m square and 3 m high, two points per voxel; one stands on the straight line.
    let trunks = [(30, -2), (49, 1), (52, -14), (70, 1), (40, 18), (63, -6), (82, 12), (22, 11)];
    let mut voxels = Vec::new();
    let mut points = Vec::new();
    for (i0, j0) in trunks {
        for i in i0..i0 + 3 {
            for j in j0..j0 + 3 {
                for k in 0..30 {
                    voxels.push([i, j, k]);
                    for (dx, dy) in [(-0.02, -0.02), (0.02, 0.01)] {
                        let c = |n: i64, d: f64| ((n as f64 + 0.5) * CELL + d) as f32;
                        points.push([c(i, dx), c(j, dy), c(k, 0.0)]);
                    }
                }
            }
        }
    }
    sandbox.write("forest.ply", ply("binary_little_endian", &points));
    sandbox.write(
        "forest.toml",
        "[horizon]\nsteps = 40\ndt = 0.25\n[start]\nposition = [0.0, 0.0, 1.0]\n[goal]\nposition = [10.0, 0.5, 1.5]\n\
         [limits]\nmax_accel = [3.0, 3.0, 2.0]\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\n\
         obstacle = 500.0\n[penalty]\nalpha = 50.0\nsamples_per_step = 4\n[initial_guess]\nstrategy = \"global\"\n\
         [vehicle]\nradius = 0.1\n[map]\nfile = \"forest.ply\"\nresolution = 0.1\n",
    );
    let run = sandbox.plan(&["--config", "forest.toml", "--out", "f.csv", "--summary", "f.json", "--require-goal"]);
    run.expect_no_panic().expect_code(0);
    let summary = sandbox.json("f.json");
    assert_eq!(summary["map"]["occupied_cells"], voxels.len() as u64);
    assert_eq!(summary["route_search"]["connected"], true);
    assert!(!summary["routes"].as_array().unwrap().is_empty());
    let csv = sandbox.read_string("f.csv");
    let nearest = nearest_cell::<3>(&csv, 0.25, 25, &voxels);
    assert!(nearest >= 0.1, "the body's centre comes within {nearest} m of an occupied voxel");
    let end = last_position::<3>(&csv);
    assert!((0..3).map(|a| (end[a] - [10.0, 0.5, 1.5][a]).powi(2)).sum::<f64>().sqrt() < 0.05, "ends at {end:?}");
}

#[test]
fn a_class_search_stopped_at_its_limit_says_so_and_still_returns_the_shortest_route() {
    // Before issue 23 the search stopped at 200 000 states here and said "no route".
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&["--config", &crate::common::scenarios::fixture_path("pocket"), "--summary", "p.json"]);
    run.expect_no_panic();
    let stderr = run.stderr.clone();
    assert!(!stderr.contains("no route") && stderr.contains("limit of work"), "{stderr}");
    let summary = sandbox.json("p.json");
    let search = &summary["route_search"];
    assert_eq!((search["connected"].as_bool(), search["capped"].as_bool()), (Some(true), Some(true)), "{search}");
    let route = &summary["routes"][0];
    let waypoints: Vec<[f64; 2]> = route["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect();
    // Out of the pocket's mouth (x < 0.0 .. the walls span x 0..11, y -1..11) and round to the goal.
    assert!(waypoints.iter().any(|p| p[0] <= 0.0), "{waypoints:?}");
    // Clear of every box of the fixture (sampled every 1 mm), which are plain [[obstacles]].
    let text = crate::common::scenarios::fixture("pocket");
    let boxes: Vec<([f64; 2], [f64; 2])> = obstacles_of(&text)
        .iter()
        .map(|b| {
            let v: Vec<f64> = b.iter().map(|&x| f64::from_bits(x)).collect();
            ([v[0], v[1]], [v[2], v[3]])
        })
        .collect();
    assert_eq!(boxes.len(), 38);
    for w in waypoints.windows(2) {
        let n = ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) / 0.001).ceil() as usize;
        for s in 1..n {
            let t = s as f64 / n as f64;
            let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
            for (lo, hi) in &boxes {
                let inside = (0..2).all(|a| lo[a] + 1e-9 < p[a] && p[a] < hi[a] - 1e-9);
                assert!(!inside, "route point {p:?} inside {lo:?}..{hi:?}");
            }
        }
    }
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage"]
fn the_plot_draws_a_map_of_thousands_of_boxes_as_the_pixels_they_cover_without_labels() {
    // 40 000 single cells, none touching another (a dotted grid), 2 m beyond the seed's goal.
    let sandbox = Sandbox::new();
    let cells: Vec<[i64; 2]> = (0..200).flat_map(|j| (0..200).map(move |i| [2 * i, 2 * j])).collect();
    write_grid(&sandbox, "dots", (400, 400), &cells);
    let yaml = sandbox.read_string("dots.yaml").replace("origin: [0.0, 0.0, 0.0]", "origin: [12.0, 0.0, 0.0]");
    sandbox.write("dots.yaml", yaml);
    sandbox.write("dots.toml", seed_text() + "\n[map]\nfile = \"dots.yaml\"\n");
    let run = sandbox.plan(&["--config", "dots.toml", "--out", "d.csv", "--summary", "d.json", "--plot", "d.svg"]);
    run.expect_no_panic().expect_code(0);
    assert_eq!(sandbox.json("d.json")["map"]["boxes"], 40_000);
    let svg = sandbox.read_string("d.svg");
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.len() < 3_000_000, "the plot is {} bytes", svg.len());
    let fill = plan::io::plot::OBSTACLE_FILL;
    let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", fill.0, fill.1, fill.2);
    let rects: Vec<&str> = svg.lines().filter(|l| l.trim_start().starts_with("<rect") && l.contains(&fill)).collect();
    // The seed's own box is one of the map-scale rectangles too: at most MAX_MAP_RECTS (the
    // grid coarsens until they fit), and at least one per pixel row the dots cover.
    let most = plan::io::plot::MAX_MAP_RECTS;
    assert!((100..=most).contains(&rects.len()), "{} obstacle rectangles", rects.len());
    assert!(!svg.contains(">#39999<") && !svg.contains(">#0<"), "per-box labels at map scale");
    // The filled area lies where the map is: right of x = 12 m, the seed box's pixels aside.
    let x_of = |l: &str| -> f64 {
        let at = l.find(" x=\"").unwrap() + 4;
        l[at..].split('"').next().unwrap().parse().unwrap()
    };
    let leftmost = rects.iter().map(|l| x_of(l)).fold(f64::INFINITY, f64::min);
    let far = rects.iter().filter(|l| x_of(l) > leftmost + 50.0).count();
    assert!(far >= rects.len() - 10, "{far} of {} rectangles on the map", rects.len());
}
