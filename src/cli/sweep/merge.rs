//! `plan sweep --merge`: results.csv and sweep.json from the shards in DIR/shards, refused when
//! any shard is missing or was run with another spec. The rows are the shards' rows in point
//! order, so results.csv is the one a one-machine run writes (time columns aside).

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use plan::io::config::Base;
use plan::io::sweep::spec::{Spec, differences, spec_hash};

use crate::cli::error::AppError;
use crate::cli::sweep::coordinator::{Layout, Tally, exit_code, publish, summary_line, sweep_json};
use crate::cli::sweep::{Checked, SweepCli};

pub(super) fn run(cli: &SweepCli) -> Result<ExitCode, AppError> {
    let started = Instant::now();
    let spec = Spec::load(&cli.spec)?;
    let base = Base::load(&spec.config)
        .map_err(|e| AppError::Usage(format!("{}: config = {:?}: {e}", cli.spec.display(), spec.config_as_written)))?;
    let canonical = spec.canonical();
    let hash = spec_hash(&canonical, base.text());
    let shards_dir = cli.out_dir.join("shards");
    let summaries = read_shard_summaries(&shards_dir)?;
    let Some(count) = summaries.first().map(|(_, s)| s["shard"]["count"].as_u64().unwrap_or(0) as usize) else {
        return Err(AppError::Usage(format!(
            "--merge: {} holds no shard summaries (I.json); run the shards first (plan sweep SPEC --out-dir DIR --shard I/N)",
            shards_dir.display()
        )));
    };
    let mut found = vec![None; count];
    for (index, summary) in &summaries {
        let n = summary["shard"]["count"].as_u64().unwrap_or(0) as usize;
        if n != count {
            return Err(AppError::Usage(format!(
                "--merge: {} holds shards of two splits ({index}/{n} and others of {count}); remove the stale ones",
                shards_dir.display()
            )));
        }
        if summary["spec_hash"].as_str() != Some(hash.as_str()) {
            let mut changes = differences(&summary["spec"], &canonical);
            if changes.is_empty() {
                changes.push("the base config changed".into());
            }
            return Err(AppError::Usage(format!(
                "--merge: shard {index} was run with another spec than {}:\n  {}",
                cli.spec.display(),
                changes.join("\n  ")
            )));
        }
        if *index < count {
            found[*index] = Some(summary);
        }
    }
    let missing: Vec<String> =
        found.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| i.to_string()).collect();
    if !missing.is_empty() {
        return Err(AppError::Usage(format!(
            "--merge: {} of {count} shards are missing in {}: {}; run them (--shard I/{count}, or the array tasks) and merge again",
            missing.len(),
            shards_dir.display(),
            missing.join(", ")
        )));
    }
    // The rows, shard by shard: each shard's CSV holds its points in order.
    let mut header: Option<csv::StringRecord> = None;
    let mut records = Vec::with_capacity(spec.points());
    for i in 0..count {
        let path = shards_dir.join(format!("{i}.csv"));
        let unreadable = |e: &dyn std::fmt::Display| AppError::Usage(format!("--merge: {}: {e}", path.display()));
        let mut reader = csv::Reader::from_path(&path).map_err(|e| unreadable(&e))?;
        let h = reader.headers().map_err(|e| unreadable(&e))?.clone();
        match &header {
            Some(first) if *first != h => return Err(unreadable(&"its columns differ from shard 0's")),
            _ => header = Some(h),
        }
        for r in reader.records() {
            records.push(r.map_err(|e| unreadable(&e))?);
        }
    }
    let header = header.expect("at least one shard");
    for (expected, r) in records.iter().enumerate() {
        if r.get(0).and_then(|p| p.parse::<usize>().ok()) != Some(expected) {
            return Err(AppError::Usage(format!(
                "--merge: the shards do not hold points 0..{} in order (row {expected} is point {:?}); run the missing shards again",
                spec.points(),
                r.get(0).unwrap_or("")
            )));
        }
    }
    if records.len() != spec.points() {
        return Err(AppError::Usage(format!(
            "--merge: the shards hold {} rows; the spec has {} points",
            records.len(),
            spec.points()
        )));
    }
    let column = |name: &str| header.iter().position(|h| h == name);
    let tallies = tallies(&records, &column).ok_or_else(|| {
        AppError::Usage(format!("--merge: {} lack the result columns of plan sweep", shards_dir.display()))
    })?;
    let wall: f64 = found.iter().flatten().filter_map(|s| s["timing"]["wall_seconds"].as_f64()).sum();
    let timing = serde_json::json!({
        "wall_seconds_of_shards": wall,
        "solve_seconds": tallies.iter().map(|t| t.solve_seconds).sum::<f64>(),
        "merge_seconds": started.elapsed().as_secs_f64(),
        "shards": count,
    });
    let checked = Checked { spec, canonical, spec_hash: hash };
    // The options the shards ran with (checked equal below).
    let first = found[0].expect("no shard is missing");
    let options = (first["warm_start"].as_str().unwrap_or("none"), first["trajectories"].as_bool().unwrap_or(true));
    for (i, s) in found.iter().flatten().enumerate() {
        if s["warm_start"] != first["warm_start"] || s["trajectories"] != first["trajectories"] {
            return Err(AppError::Usage(format!(
                "--merge: shard {i} ran with other options than shard 0 (--warm-start {}, trajectories {}); run it again",
                s["warm_start"], s["trajectories"]
            )));
        }
    }
    let summary = sweep_json(&checked, cli, options, None, &tallies, timing);
    let layout = Layout::new(&cli.out_dir, None);
    publish(
        &layout,
        |w| {
            let mut out = csv::Writer::from_writer(w);
            let err = |e: csv::Error| std::io::Error::other(e);
            out.write_record(&header).map_err(err)?;
            for r in &records {
                out.write_record(r).map_err(err)?;
            }
            out.flush()
        },
        &summary,
    )?;
    if !cli.quiet {
        let line = summary_line(&tallies, None, &layout.results, started.elapsed(), f64::NAN);
        eprintln!("{} (merged from {count} shards)", line.split(" (nan points/s").next().unwrap_or(&line));
    }
    Ok(ExitCode::from(exit_code(&tallies)))
}

/// Every `I.json` in the shards directory, with its I.
fn read_shard_summaries(dir: &Path) -> Result<Vec<(usize, serde_json::Value)>, AppError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(AppError::Usage(format!("--merge: cannot read {}: {e}", dir.display()))),
    };
    let mut out = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(index) = name.to_str().and_then(|n| n.strip_suffix(".json")).and_then(|n| n.parse::<usize>().ok())
        else {
            continue;
        };
        let path = entry.path();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| AppError::Usage(format!("--merge: cannot read {}: {e}", path.display())))?;
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| AppError::Usage(format!("--merge: {} is not a shard summary: {e}", path.display())))?;
        out.push((index, value));
    }
    out.sort_by_key(|(i, _)| *i);
    Ok(out)
}

fn tallies(records: &[csv::StringRecord], column: &dyn Fn(&str) -> Option<usize>) -> Option<Vec<Tally>> {
    let (status, converged, exit, collision, goal, seconds) = (
        column("status")?,
        column("converged")?,
        column("exit_code")?,
        column("collision_free")?,
        column("goal_reached")?,
        column("solve_seconds")?,
    );
    records
        .iter()
        .map(|r| {
            Some(Tally {
                status: r.get(status)?.to_string(),
                converged: r.get(converged)? == "true",
                exit_code: r.get(exit)?.parse().ok()?,
                collision_free: r.get(collision)? == "true",
                goal_reached: r.get(goal)? == "true",
                solve_seconds: r.get(seconds)?.parse().ok()?,
            })
        })
        .collect()
}
