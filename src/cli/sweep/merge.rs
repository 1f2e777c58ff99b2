//! `plan sweep --merge`: results.csv and sweep.json from the shards of DIR, refused when any
//! shard is missing or unfinished, was run with another spec or options, or when a trajectory no
//! longer matches its record. The rows come from the shards' journals (each line checked by its
//! CRC), written by the same writer as a one-machine run, so results.csv is that run's (time
//! column aside).

use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::Instant;

use plan::io::sweep::journal::{Journal, Manifest};
use plan::io::sweep::record::{self, PointResult, status, trajectory_name};
use plan::io::sweep::spec::shard_points;

use crate::cli::error::AppError;
use crate::cli::signals::Signals;
use crate::cli::sweep::coordinator::{Layout, Tally, exit_code, publish, summary_line, sweep_json, trajectory_intact};
use crate::cli::sweep::{Checked, EXIT_UNFINISHED, SweepCli, check, describe_difference};

pub(super) fn run(cli: &SweepCli) -> Result<ExitCode, AppError> {
    let started = Instant::now();
    let usage = |m: String| AppError::Usage(format!("--merge: {m}"));
    let signals = Signals::install()?;
    let dir = &cli.out_dir;
    let Some(manifest) = Manifest::read(dir)? else {
        return Err(usage(format!(
            "{} holds no sweep (no manifest.json); run the shards first (plan sweep SPEC --out-dir DIR --shard I/N)",
            dir.display()
        )));
    };
    let Some(count) = manifest.shards else {
        return Err(usage(format!(
            "{} holds a sweep run whole, not in shards; that run writes results.csv itself (--resume finishes it)",
            dir.display()
        )));
    };
    let layouts: Vec<Layout> = (0..count).map(|i| Layout::new(dir, Some((i, count)))).collect();
    // A shard is finished when its summary is published (after its last point).
    // (a shard whose workers kept dying on some point publishes none: --resume retries those)
    let missing: Vec<usize> = (0..count).filter(|&i| !layouts[i].summary.exists()).collect();
    if !missing.is_empty() {
        let names: Vec<String> = missing.iter().map(usize::to_string).collect();
        let begun: Vec<String> =
            missing.iter().filter(|&&i| layouts[i].journal.exists()).map(usize::to_string).collect();
        let example = missing[0];
        eprintln!(
            "plan sweep: --merge: {} of {count} shards are missing or unfinished in {}: {}{}; nothing was written. \
             Run each with --resume (`plan sweep SPEC --out-dir DIR --shard I/{count} --resume`, or \
             `sbatch examples/slurm/sweep.sbatch SPEC DIR --shard {example}/{count} --resume`), then merge again",
            missing.len(),
            dir.join("shards").display(),
            names.join(", "),
            if begun.is_empty() {
                " (none started)".to_string()
            } else {
                format!(" (started, with a journal: {}; their output files say why they stopped)", begun.join(", "))
            },
        );
        return Ok(ExitCode::from(EXIT_UNFINISHED));
    }
    // The spec checked as a run checks it, so each row's problem can be compared with today's
    // (after the cheap refusals: validating 10^6 points takes ~20 CPU-s).
    let (checked, hashes) = check(&cli.spec, (cli.quiet, cli.progress_every), &signals, |total| 0..total)?;
    let Checked { spec, canonical, spec_hash: hash, base_config } = checked;
    let now = Manifest {
        spec: canonical.clone(),
        spec_hash: hash.clone(),
        base_config: base_config.clone(),
        points: spec.points(),
        ..manifest.clone()
    };
    let changes: Vec<String> = manifest.differences(&now).iter().map(describe_difference).collect();
    if !changes.is_empty() {
        return Err(usage(format!(
            "{}'s shards were run with another spec than {}:\n  {}",
            dir.display(),
            cli.spec.display(),
            changes.join("\n  ")
        )));
    }
    let total = spec.points();
    let mut rows: Vec<PointResult> = Vec::with_capacity(total);
    let mut shard_seconds = 0.0;
    for (i, layout) in layouts.iter().enumerate() {
        let recovered = Journal::read(&layout.journal)?;
        if recovered.header.shard != Some([i, count]) || !recovered.header.manifest.differences(&manifest).is_empty() {
            return Err(usage(format!(
                "{} is not shard {i}/{count} of this sweep; run shard {i} again into a fresh --out-dir",
                layout.journal.display()
            )));
        }
        let range = shard_points(total, i, count);
        let mut latest: BTreeMap<usize, PointResult> = BTreeMap::new();
        for r in recovered.records.into_iter().filter(|r| range.contains(&r.point)) {
            latest.insert(r.point, r);
        }
        let rerun = format!("run shard {i} again with --shard {i}/{count} --resume, then merge");
        if let Some(p) = range.clone().find(|p| !latest.contains_key(p)) {
            return Err(usage(format!("{} lacks point {p}; {rerun}", layout.journal.display())));
        }
        if let Some(r) = latest.values().find(|r| r.status == status::WORKER_DIED) {
            // A crash is no result (a shard of an older plan published such rows).
            eprintln!(
                "plan sweep: --merge: point {} of shard {i} has no result (its worker died: {}); nothing was written; \
                 {rerun}",
                r.point,
                r.message.as_deref().unwrap_or("")
            );
            return Ok(ExitCode::from(EXIT_UNFINISHED));
        }
        if let Some(r) = latest.values().find(|r| r.problem_hash != hashes.of(r.point)) {
            return Err(usage(format!(
                "point {}'s problem changed since shard {i} solved it (problem_hash {} then, {} now: a file the config \
                 reads, such as initial_guess.from_csv, changed); run the sweep again into a fresh --out-dir",
                r.point,
                r.problem_hash,
                hashes.of(r.point)
            )));
        }
        if manifest.trajectories {
            let changed: Vec<String> = latest
                .values()
                .filter(|r| r.converged && !trajectory_intact(&layout.trajectories, r))
                .map(|r| trajectory_name(r.point))
                .collect();
            if !changed.is_empty() {
                return Err(usage(format!(
                    "{} trajectories of shard {i} are missing or no longer match its journal (size and CRC-32): {}{}; {rerun}",
                    changed.len(),
                    changed.iter().take(5).cloned().collect::<Vec<_>>().join(", "),
                    if changed.len() > 5 { ", …" } else { "" }
                )));
            }
        }
        shard_seconds += std::fs::read_to_string(&layout.summary)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["timing"]["wall_seconds"].as_f64())
            .unwrap_or(0.0);
        rows.extend(latest.into_values());
    }
    let tallies: Vec<Tally> = rows.iter().map(Tally::from).collect();
    let timing = serde_json::json!({
        "wall_seconds_of_shards": shard_seconds,
        "solve_seconds": tallies.iter().map(|t| t.solve_seconds).sum::<f64>(),
        "merge_seconds": started.elapsed().as_secs_f64(),
        "shards": count,
    });
    let checked = Checked { spec, canonical, spec_hash: hash, base_config };
    let warm = manifest.warm_start == "neighbour";
    let check = warm.then_some(manifest.warm_start_check);
    let options = (manifest.warm_start.as_str(), check, manifest.trajectories);
    let summary = sweep_json(&checked, cli, options, None, &tallies, timing);
    let layout = Layout::new(dir, None);
    let keys = checked.spec.keys();
    publish(&layout, |w| record::write_results(w, &keys, warm, &rows), &summary)?;
    if !cli.quiet {
        let line = summary_line(&tallies, None, check, &layout.results, started.elapsed(), None);
        eprintln!("{line} (merged from {count} shards)");
    }
    Ok(ExitCode::from(exit_code(&tallies)))
}
