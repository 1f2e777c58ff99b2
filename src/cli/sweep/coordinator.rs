//! A sweep run (the whole spec or one shard): the output directory and its journal (fresh, or
//! resumed and checked), the worker processes and the chunks handed to them, progress, signals,
//! and the final results.csv and sweep.json.

use std::collections::{BTreeMap, VecDeque};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitCode};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use plan::io::output::PendingOutput;
use plan::io::paths::Destination;
use plan::io::sweep::journal::{FORMAT, Header, Journal, MANIFEST, Manifest};
use plan::io::sweep::record::{self, ColdCheck, PointResult, Start, status, trajectory_name};
use plan::io::sweep::spec::{cell, chunks, shard_points};

use crate::cli::error::AppError;
use crate::cli::lines::Event;
use crate::cli::signals::Signals;
use crate::cli::sweep::{Checked, EXIT_UNFINISHED, Hashes, SweepCli, WarmStart, check, describe_difference};
use crate::cli::verdict::{EXIT_NOT_CONVERGED, EXIT_OK};

/// Where one sweep unit (the whole sweep, or shard I) keeps its files.
pub(super) struct Layout {
    pub(super) dir: PathBuf,
    pub(super) journal: PathBuf,
    pub(super) results: PathBuf,
    pub(super) summary: PathBuf,
    pub(super) trajectories: PathBuf,
}

impl Layout {
    pub(super) fn new(dir: &Path, shard: Option<(usize, usize)>) -> Layout {
        let (journal, results, summary) = match shard {
            None => (dir.join("journal"), dir.join("results.csv"), dir.join("sweep.json")),
            Some((i, _)) => {
                let shards = dir.join("shards");
                (shards.join(format!("{i}.journal")), shards.join(format!("{i}.csv")), shards.join(format!("{i}.json")))
            }
        };
        Layout { dir: dir.to_path_buf(), journal, results, summary, trajectories: dir.join("trajectories") }
    }
}

fn io_error(what: impl std::fmt::Display) -> impl Fn(std::io::Error) -> AppError {
    move |e| AppError::Sweep(format!("{what}: {e}"))
}

pub(super) fn run(cli: &SweepCli, shard: Option<(usize, usize)>, shard_from_slurm: bool) -> Result<ExitCode, AppError> {
    let started = Instant::now();
    // Handlers first: a signal while validating ends the run with nothing written.
    let signals = Signals::install()?;
    signals.farewell("plan: error: interrupted by {signal} before any point was solved; nothing was written");
    // 1. Everything is checked before anything is solved or written (a shard checks its own points).
    let warm_start_check = cli.warm_start_check()?;
    let unit = |total: usize| shard.map_or(0..total, |(i, n)| shard_points(total, i, n));
    let (checked, hashes) = check(&cli.spec, (cli.quiet, cli.progress_every), &signals, unit)?;
    let total = checked.spec.points();
    let mine = unit(total);
    let layout = Layout::new(&cli.out_dir, shard);
    let manifest = Manifest {
        plan_sweep_manifest: FORMAT,
        spec: checked.canonical.clone(),
        spec_hash: checked.spec_hash.clone(),
        base_config: checked.base_config.clone(),
        points: total,
        shards: shard.map(|(_, n)| n),
        warm_start: cli.warm_start.name().to_string(),
        warm_start_check,
        trajectories: !cli.no_trajectories,
        max_seconds: cli.max_seconds,
    };
    let header = Header { plan_sweep_journal: FORMAT, manifest, shard: shard.map(|(i, n)| [i, n]) };
    signals.farewell(
        "plan sweep: interrupted by {signal} before any point was solved; the same command with --resume starts or continues the sweep",
    );
    let (mut journal, mut done, notes, _lock) =
        open_journal(cli, &layout, &header, &hashes, mine.clone(), shard_from_slurm)?;
    signals.farewell(stopped_message(done.len(), mine.len()));
    if !cli.quiet {
        for note in &notes {
            eprintln!("plan sweep: {note}");
        }
    }
    // 2. Solve what is missing: the unit's part of each chunk (a small spec's shard may start or
    // end inside one).
    let pending: VecDeque<Vec<usize>> = chunks(total)
        .into_iter()
        .map(|c| c.start.max(mine.start)..c.end.min(mine.end))
        .map(|c| c.filter(|p| !done.contains_key(p)).collect::<Vec<_>>())
        .filter(|c| !c.is_empty())
        .collect();
    let to_solve: usize = pending.iter().map(Vec::len).sum();
    let progress = Progress::new(cli, (mine.len(), mine.len() - to_solve), &done, shard);
    let solve_started = Instant::now();
    let jobs = cli.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let mut pool = Pool { cli, hash: &checked.spec_hash, checked: &checked, hashes: &hashes, spawned: 0, restarts: 0 };
    let stopped = pool.drive(jobs.min(pending.len()).max(1), pending, &mut journal, &mut done, &progress, &signals)?;
    journal.sync().map_err(io_error(journal.path().display()))?;
    progress.finish();
    let solved_now = done.len() - (mine.len() - to_solve);
    let rate = solved_now as f64 / solve_started.elapsed().as_secs_f64().max(1e-9);
    if stopped.is_some() {
        return Ok(signals.report()); // the signal thread says how far the sweep got
    }
    // A point whose worker kept dying has no result: nothing is published, --resume retries it.
    let died: Vec<usize> =
        mine.clone().filter(|p| done.get(p).is_some_and(|r| r.status == status::WORKER_DIED)).collect();
    if !died.is_empty() {
        let shown: Vec<String> = died.iter().take(10).map(usize::to_string).collect();
        let rerun = shard.map_or_else(
            || "the same command with --resume".to_string(),
            |(i, n)| {
                format!("the same command with --resume (or sbatch examples/slurm/sweep.sbatch SPEC DIR --shard {i}/{n} --resume)")
            },
        );
        eprintln!(
            "plan sweep: unfinished: the worker process solving {} of {} points died {MAX_ATTEMPTS} times (a crash, a \
             signal, the OOM killer): point{} {}{}; they are recorded as worker_died in {}, not as results, and {} was \
             not written; {rerun} solves them again (after giving the task more memory, if it was the OOM killer)",
            died.len(),
            mine.len(),
            if died.len() == 1 { "" } else { "s" },
            shown.join(", "),
            if died.len() > shown.len() { ", …" } else { "" },
            journal.path().display(),
            layout.results.display(),
        );
        return Ok(ExitCode::from(EXIT_UNFINISHED));
    }
    // 3. Publish: every trajectory on disk first, then results and the summary, each atomically.
    let rows: Vec<PointResult> =
        mine.clone().map(|p| done.remove(&p).expect("every point of the unit is done")).collect();
    finish_trajectories(&layout, &rows)?;
    let timing = serde_json::json!({
        "wall_seconds": started.elapsed().as_secs_f64(),
        "solve_seconds": rows.iter().map(|r| r.solve_seconds).sum::<f64>(),
        "solved_by_this_run": solved_now,
        "points_per_second": rate,
        "jobs": jobs,
        "worker_restarts": pool.restarts,
    });
    let tallies: Vec<Tally> = rows.iter().map(Tally::from).collect();
    let check = (cli.warm_start == WarmStart::Neighbour).then_some(header.manifest.warm_start_check);
    let options = (cli.warm_start.name(), check, !cli.no_trajectories);
    let summary = sweep_json(&checked, cli, options, shard.map(|s| (s, mine.clone())), &tallies, timing);
    let keys = checked.spec.keys();
    publish(&layout, |w| record::write_results(w, &keys, cli.warm_start == WarmStart::Neighbour, &rows), &summary)?;
    let code = exit_code(&tallies);
    if !cli.quiet {
        eprintln!("{}", summary_line(&tallies, shard, check, &layout.results, started.elapsed(), Some(rate)));
    }
    Ok(ExitCode::from(code))
}

/// What a signal says once `done` of the unit's `unit` points are journaled.
fn stopped_message(done: usize, unit: usize) -> String {
    format!(
        "plan sweep: interrupted by {{signal}}: {done} of {unit} points done, {} left; the same command with --resume solves only those",
        unit - done
    )
}

/// Journals `r` and counts it in what a signal says, in one whole step: a signal ends the sweep
/// before the record or after it, never inside it.
fn record(journal: &mut Journal, signals: &Signals, r: &PointResult, done: &Done, unit: usize) -> Result<(), AppError> {
    let counted = done.len() + usize::from(!done.contains_key(&r.point));
    plan::io::output::whole(|| {
        journal.append(r).map_err(io_error(journal.path().display()))?;
        signals.farewell(stopped_message(counted, unit));
        Ok(())
    })
}

/// What the counts of a sweep need of each row (from a result, or a shard's CSV row).
#[derive(Debug, Clone)]
pub(super) struct Tally {
    pub(super) status: String,
    pub(super) converged: bool,
    pub(super) exit_code: u8,
    pub(super) collision_free: bool,
    pub(super) goal_reached: bool,
    pub(super) solve_seconds: f64,
    /// Whether the point started warm, its cost and its cold check (`--warm-start-check`).
    pub(super) warm: bool,
    pub(super) cost: f64,
    pub(super) cold_check: Option<ColdCheck>,
}

impl From<&PointResult> for Tally {
    fn from(r: &PointResult) -> Tally {
        Tally {
            status: r.status.clone(),
            converged: r.converged,
            exit_code: r.exit_code,
            collision_free: r.collision_free,
            goal_reached: r.goal_reached,
            solve_seconds: r.solve_seconds,
            warm: matches!(r.start, Start::Warm { .. }),
            cost: r.cost,
            cold_check: r.cold_check,
        }
    }
}

/// 0 when every point's exit code is 0, else 1.
pub(super) fn exit_code(rows: &[Tally]) -> u8 {
    if rows.iter().all(|r| r.exit_code == 0) { EXIT_OK } else { EXIT_NOT_CONVERGED }
}

/// Whether a warm solve's cost exceeds the cold one's by more than the relative tolerance that
/// tells two optima apart (`record::CHANGED_COST`).
fn costlier(warm: f64, cold: f64) -> bool {
    warm - cold > record::CHANGED_COST * warm.abs().max(cold.abs())
}

/// What `--warm-start-check` found over a sweep's rows.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct WarmCheck {
    /// K of `--warm-start-check` (0: no checks).
    pub(super) every: usize,
    pub(super) warm_started: usize,
    /// Warm-started points also solved cold.
    pub(super) checked: usize,
    /// Checked points whose two solves both converged (the others are not compared).
    pub(super) compared: usize,
    pub(super) left_cold_optimum: usize,
    /// Points that left the cold optimum for one costlier by more than 1e-6 relative.
    pub(super) costlier: usize,
    /// The median of (warm cost − cold cost) / |cold cost| over the costlier points.
    pub(super) median_cost_increase: Option<f64>,
}

impl WarmCheck {
    pub(super) fn of(rows: &[Tally], every: usize) -> WarmCheck {
        let checks: Vec<(f64, ColdCheck)> = rows.iter().filter_map(|r| r.cold_check.map(|c| (r.cost, c))).collect();
        let left: Vec<(f64, ColdCheck)> =
            checks.iter().copied().filter(|(_, c)| c.left_cold_optimum == Some(true)).collect();
        let mut increases: Vec<f64> = left
            .iter()
            .filter(|(warm, c)| costlier(*warm, c.cost))
            .map(|(warm, c)| (warm - c.cost) / c.cost.abs())
            .collect();
        increases.sort_by(f64::total_cmp);
        let median = match increases.len() {
            0 => None,
            n if n % 2 == 1 => Some(increases[n / 2]),
            n => Some(0.5 * (increases[n / 2 - 1] + increases[n / 2])),
        };
        WarmCheck {
            every,
            warm_started: rows.iter().filter(|r| r.warm).count(),
            checked: checks.len(),
            compared: checks.iter().filter(|(_, c)| c.left_cold_optimum.is_some()).count(),
            left_cold_optimum: left.len(),
            costlier: increases.len(),
            median_cost_increase: median,
        }
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "every": self.every,
            "warm_started": self.warm_started,
            "checked": self.checked,
            "compared": self.compared,
            "left_cold_optimum": self.left_cold_optimum,
            "costlier": self.costlier,
            "median_cost_increase": self.median_cost_increase,
        })
    }

    /// The summary line's part: how many warm starts, how many checked, how many left.
    fn text(&self) -> String {
        let warm = format!("; warm starts: {}", self.warm_started);
        if self.every == 0 {
            return format!("{warm}, none checked against a cold solve (--warm-start-check 0)");
        }
        let uncompared = match self.checked - self.compared {
            0 => String::new(),
            n => format!(" ({n} not compared: a solve did not converge)"),
        };
        let checked = format!("{warm}, {} checked against a cold solve{uncompared}", self.checked);
        if self.left_cold_optimum == 0 {
            return format!("{checked}, none left the cold optimum");
        }
        let median = self.median_cost_increase.map_or_else(String::new, |m| format!(", median +{:.0} %", 100.0 * m));
        format!(
            "{checked}: warning: {} landed in another optimum than a cold start ({} costlier{median}); \
             --warm-start none solves every point cold",
            self.left_cold_optimum, self.costlier
        )
    }
}

/// The one line on stderr at the end: counts, failures by status, collisions, where, how fast,
/// and with warm starts (`check`: `Some(K)` of `--warm-start-check`) what their check found.
pub(super) fn summary_line(
    rows: &[Tally],
    shard: Option<(usize, usize)>,
    check: Option<usize>,
    results: &Path,
    elapsed: Duration,
    rate: Option<f64>,
) -> String {
    let converged = rows.iter().filter(|r| r.converged).count();
    let mut failed: BTreeMap<&str, usize> = BTreeMap::new();
    for r in rows.iter().filter(|r| !r.converged) {
        *failed.entry(r.status.as_str()).or_default() += 1;
    }
    let failed = if failed.is_empty() {
        String::new()
    } else {
        let list: Vec<String> = failed.iter().map(|(s, n)| format!("{s} {n}")).collect();
        format!(" ({})", list.join(", "))
    };
    let other = rows.iter().filter(|r| r.converged && r.exit_code != 0).count();
    let collisions = rows.iter().filter(|r| r.converged && !r.collision_free).count();
    let unit = shard.map_or_else(String::new, |(i, n)| format!(" (shard {i}/{n})"));
    format!(
        "plan sweep: {} points{unit}: {converged} converged, {} not{failed}, {other} converged with a requirement unmet, \
         {collisions} whose exact path enters an obstacle; {} in {:.1} s{}{}",
        rows.len(),
        rows.len() - converged,
        results.display(),
        elapsed.as_secs_f64(),
        rate.map_or_else(String::new, |r| format!(" ({r:.1} points/s solved)")),
        check.map_or_else(String::new, |every| WarmCheck::of(rows, every).text())
    )
}

/// An exclusive lock on the unit's journal for the whole run: two runs of one unit at once
/// would solve every point twice.
fn lock(journal: &Path) -> Result<std::fs::File, AppError> {
    let file = std::fs::File::open(journal).map_err(io_error(journal.display()))?;
    if !plan::io::os::try_lock(&file).map_err(io_error(journal.display()))? {
        return Err(running(journal));
    }
    Ok(file)
}

/// The refusal of a run whose unit another `plan sweep` is running right now.
fn running(journal: &Path) -> AppError {
    AppError::Usage(format!(
        "{}: another plan sweep is running on it (it holds the journal's lock); wait for it to end, or stop it \
         and continue with --resume; two sweeps into one --out-dir need --shard I/N each",
        journal.display()
    ))
}

/// Whether another process holds the journal's lock (a sweep running on it).
fn locked(journal: &Path) -> bool {
    std::fs::File::open(journal).is_ok_and(|f| plan::io::os::try_lock(&f).is_ok_and(|free| !free))
}

type Done = BTreeMap<usize, PointResult>;

/// The journal for this run: a new one, or (`--resume`) the existing one checked against the
/// spec and the options, with every recorded trajectory checked; the points already done, and
/// the lock held on the journal for the whole run. Every refusal comes before anything is
/// created.
fn open_journal(
    cli: &SweepCli,
    layout: &Layout,
    header: &Header,
    hashes: &Hashes,
    mine: std::ops::Range<usize>,
    shard_from_slurm: bool,
) -> Result<(Journal, Done, Vec<String>, std::fs::File), AppError> {
    let usage = |m: String| AppError::Usage(m);
    if layout.dir.exists() && !layout.dir.is_dir() {
        return Err(usage(format!("--out-dir {} is not a directory", layout.dir.display())));
    }
    // One directory, one sweep: the manifest of the first run into it must match.
    let refuse_other = |was: &Manifest| -> Result<(), AppError> {
        let changes: Vec<String> = was.differences(&header.manifest).iter().map(describe_difference).collect();
        if changes.is_empty() {
            return Ok(());
        }
        let slurm = if shard_from_slurm {
            "\n(the shard was taken from SLURM_ARRAY_TASK_ID/_MIN/_COUNT; unset them, or give --shard, to run otherwise)"
        } else {
            ""
        };
        Err(usage(format!(
            "{} holds another sweep ({}); refusing to mix results:\n  {}{slurm}\n\
             Run the original spec and options again (with --resume to continue), or choose another --out-dir",
            layout.dir.display(),
            layout.dir.join(MANIFEST).display(),
            changes.join("\n  ")
        )))
    };
    if let Some(was) = Manifest::read(&layout.dir)? {
        refuse_other(&was)?;
    }
    let exists = layout.journal.try_exists().unwrap_or(true);
    let mut notes = Vec::new();
    if !exists {
        if !cli.resume {
            for existing in [&layout.results, &layout.summary] {
                if existing.exists() {
                    return Err(usage(format!(
                        "{} already exists (from another sweep); choose another --out-dir or remove it",
                        existing.display()
                    )));
                }
            }
        }
        // A fresh start never overwrites trajectory files it did not write.
        let stray: Vec<String> = mine
            .clone()
            .map(|p| layout.trajectories.join(trajectory_name(p)))
            .filter(|path| path.exists())
            .take(3)
            .map(|path| path.display().to_string())
            .collect();
        if !stray.is_empty() {
            return Err(usage(format!(
                "{} already holds trajectories of this sweep's points ({}…) but no journal; \
                 choose another --out-dir, or remove them",
                layout.trajectories.display(),
                stray.join(", ")
            )));
        }
        let parent = layout.journal.parent().expect("the journal is inside DIR");
        for dir in [parent, layout.trajectories.as_path()] {
            if dir == layout.trajectories && !header.manifest.trajectories {
                continue;
            }
            std::fs::create_dir_all(dir)
                .map_err(|e| usage(format!("--out-dir: cannot create {}: {e}", dir.display())))?;
        }
        if let Some(first) = header.manifest.create(&layout.dir)? {
            refuse_other(&first)?; // another shard wrote it a moment ago
        }
        let journal = Journal::create(&layout.journal, header).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                // Another sweep started into DIR in the same instant and created it first.
                running(&layout.journal)
            } else {
                usage(format!("--out-dir: cannot create the journal {}: {e}", layout.journal.display()))
            }
        })?;
        let lock = lock(&layout.journal)?;
        return Ok((journal, Done::new(), notes, lock));
    }
    if !cli.resume {
        if locked(&layout.journal) {
            return Err(running(&layout.journal));
        }
        return Err(usage(format!(
            "{} already holds a sweep ({}); add --resume to continue it, or choose another --out-dir",
            layout.dir.display(),
            layout.journal.display()
        )));
    }
    // Locked before it is read: a second run of this unit must not cut off what the first appends.
    let lock = lock(&layout.journal)?;
    let recovered = Journal::read(&layout.journal)?;
    let was = &recovered.header;
    let mut changes: Vec<String> = was.manifest.differences(&header.manifest).iter().map(describe_difference).collect();
    if was.shard != header.shard {
        let show = |s: Option<[usize; 2]>| s.map_or("the whole sweep".to_string(), |[i, n]| format!("shard {i}/{n}"));
        changes.push(format!("it was {}, now {}", show(was.shard), show(header.shard)));
    }
    if !changes.is_empty() {
        return Err(usage(format!(
            "--resume: {} was started with another spec or options; refusing to mix results:\n  {}\n\
             Run the original spec again with --resume, or choose another --out-dir",
            layout.journal.display(),
            changes.join("\n  ")
        )));
    }
    // (a directory whose manifest.json was lost gets it back; an existing one was checked above)
    header.manifest.create(&layout.dir)?;
    if let Some((line, count)) = recovered.dropped {
        notes.push(format!(
            "{}: line {line} is torn or damaged (an interrupted write); it and the {} after it are redone",
            layout.journal.display(),
            count - 1
        ));
    }
    let mut done = Done::new();
    let mut redo = 0usize;
    let mut died_at = Vec::new();
    for r in recovered.records {
        if !mine.contains(&r.point) {
            continue;
        }
        if r.status == status::WORKER_DIED {
            // A crash or the OOM killer says nothing about the point: it gets another try.
            died_at.push(r.point);
            done.remove(&r.point);
            continue;
        }
        if r.problem_hash != hashes.of(r.point) {
            return Err(usage(format!(
                "--resume: point {}'s problem changed since it was solved (problem_hash {} then, {} now: a file the \
                 config reads, such as initial_guess.from_csv, changed); choose another --out-dir",
                r.point,
                r.problem_hash,
                hashes.of(r.point)
            )));
        }
        if header.manifest.trajectories && r.converged && !trajectory_intact(&layout.trajectories, &r) {
            redo += 1;
            done.remove(&r.point);
            continue;
        }
        done.insert(r.point, r);
    }
    if redo > 0 {
        notes.push(format!("{redo} recorded points have a missing or changed trajectory file; they are solved again"));
    }
    // (a point retried by an earlier --resume has a later record)
    died_at.retain(|p| !done.contains_key(p));
    died_at.sort_unstable();
    died_at.dedup();
    let died = died_at.len();
    if died > 0 {
        notes.push(format!("{died} points whose worker process died are solved again"));
    }
    if header.manifest.warm_start == WarmStart::Neighbour.name() {
        // The points after a dead one in its chunk were solved along a chain that started cold
        // after it; an uninterrupted run chains them from it, so they are solved again too.
        let mut after = 0usize;
        for p in died_at {
            let end = (p / plan::io::sweep::spec::CHUNK + 1) * plan::io::sweep::spec::CHUNK;
            for q in p + 1..end {
                after += usize::from(done.remove(&q).is_some());
            }
        }
        if after > 0 {
            notes.push(format!(
                "{after} points after them in their chunks (--warm-start neighbour chains) are solved again too"
            ));
        }
    }
    remove_stale_temporaries(layout, mine);
    let journal =
        Journal::reopen(&layout.journal, recovered.valid_bytes).map_err(io_error(layout.journal.display()))?;
    Ok((journal, done, notes, lock))
}

/// Whether the point's trajectory file is the one its record describes (size and CRC-32).
pub(super) fn trajectory_intact(dir: &Path, r: &PointResult) -> bool {
    let Some(check) = r.trajectory else { return false };
    let path = dir.join(trajectory_name(r.point));
    match std::fs::metadata(&path) {
        Ok(m) if m.len() == check.bytes => std::fs::read(&path).is_ok_and(|b| record::FileCheck::of(&b) == check),
        _ => false,
    }
}

/// The temporary files a killed run of this unit left behind: `.NNNNNN.csv.*.tmp` of its points,
/// and those of its results and summary.
fn remove_stale_temporaries(layout: &Layout, mine: std::ops::Range<usize>) {
    for output in [&layout.results, &layout.summary] {
        let (Some(dir), Some(name)) = (output.parent(), output.file_name().and_then(|n| n.to_str())) else { continue };
        let prefix = format!(".{name}.");
        for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let file = entry.file_name();
            if file.to_str().is_some_and(|f| f.starts_with(&prefix) && f.ends_with(".tmp")) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    if mine.is_empty() {
        return;
    }
    // The subdirectories that hold this unit's points (trajectory_name).
    let per = record::TRAJECTORIES_PER_DIRECTORY;
    for sub in mine.start / per..=(mine.end - 1) / per {
        let dir = layout.trajectories.join(trajectory_name(sub * per));
        let Some(dir) = dir.parent() else { continue };
        let Ok(entries) = std::fs::read_dir(dir) else { continue };
        for entry in entries.flatten() {
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            let point = name.strip_prefix('.').and_then(|n| n.split_once(".csv.")).filter(|_| name.ends_with(".tmp"));
            if let Some((number, _)) = point
                && number.len() >= 6
                && number.parse::<usize>().is_ok_and(|p| mine.contains(&p))
            {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Makes every trajectory durable (one syncfs) and removes files of points that ended without
/// one (a worker that died after writing it).
fn finish_trajectories(layout: &Layout, rows: &[PointResult]) -> Result<(), AppError> {
    for r in rows.iter().filter(|r| r.trajectory.is_none()) {
        let path = layout.trajectories.join(trajectory_name(r.point));
        if path.exists() {
            std::fs::remove_file(&path).map_err(io_error(path.display()))?;
        }
    }
    let dir = std::fs::File::open(&layout.dir).map_err(io_error(layout.dir.display()))?;
    plan::io::os::sync_file_system(&dir).map_err(io_error(layout.dir.display()))
}

/// Writes results.csv and sweep.json (or the shard's pair), each whole or not at all.
pub(super) fn publish(
    layout: &Layout,
    results: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    summary: &serde_json::Value,
) -> Result<(), AppError> {
    let pending = PendingOutput::prepare("the results", &Destination::parse(&layout.results))?;
    let json = PendingOutput::prepare("the sweep summary", &Destination::parse(&layout.summary))?;
    let staged = vec![pending.stage(results)?, json.stage(|w| plan::io::output::write_json(w, summary))?];
    plan::io::output::publish(staged, None)?;
    Ok(())
}

/// sweep.json: the spec, its hash, the unit, counts by status and exit code, timings.
pub(super) fn sweep_json(
    checked: &Checked,
    cli: &SweepCli,
    (warm_start, check, trajectories): (&str, Option<usize>, bool),
    shard: Option<((usize, usize), std::ops::Range<usize>)>,
    rows: &[Tally],
    timing: serde_json::Value,
) -> serde_json::Value {
    let mut by_status: BTreeMap<&str, usize> = BTreeMap::new();
    let mut by_exit: BTreeMap<String, usize> = BTreeMap::new();
    for r in rows {
        *by_status.entry(r.status.as_str()).or_default() += 1;
        *by_exit.entry(r.exit_code.to_string()).or_default() += 1;
    }
    let converged = rows.iter().filter(|r| r.converged).count();
    let mut summary = serde_json::json!({
        "plan_sweep": 1,
        "schema_version": SWEEP_SCHEMA_VERSION,
        "spec_file": cli.spec.display().to_string(),
        "spec": checked.canonical,
        "spec_hash": checked.spec_hash,
        "base_config": checked.spec.config.display().to_string(),
        "keys": checked.spec.keys(),
        "points": checked.spec.points(),
        "rows": rows.len(),
        "warm_start": warm_start,
        "trajectories": trajectories,
        "exit_code": exit_code(rows),
        "counts": {
            "converged": converged,
            "not_converged": rows.len() - converged,
            "by_status": by_status,
            "by_exit_code": by_exit,
            "collisions": rows.iter().filter(|r| r.converged && !r.collision_free).count(),
            "goal_missed": rows.iter().filter(|r| r.converged && !r.goal_reached).count(),
        },
        "plan_version": env!("CARGO_PKG_VERSION"),
        "ipopt_version": plan::solver::ipopt::IPOPT_VERSION,
        "timing": timing,
    });
    if let Some(every) = check {
        summary["warm_start_check"] = WarmCheck::of(rows, every).json();
    }
    // Only a shard's own summary has `shard` (a whole sweep's and a merged one have none).
    if let Some(((i, n), range)) = shard {
        summary["shard"] =
            serde_json::json!({"index": i, "count": n, "first_point": range.start, "points": range.len()});
    }
    summary
}

/// The version of sweep.json's layout: 2 added `schema_version` and left out `shard` where there
/// is none (it was `null`).
pub(super) const SWEEP_SCHEMA_VERSION: u32 = 2;

/// Progress on stderr: a bar on a terminal; otherwise (a Slurm output file, nohup) a line every
/// `--progress-every` seconds; nothing with -q.
struct Progress {
    bar: indicatif::ProgressBar,
    failed: std::cell::Cell<usize>,
    /// Without a terminal: the seconds between lines and when the last one was printed.
    lines: Option<(f64, std::cell::Cell<Instant>)>,
    started: Instant,
    /// Points of the unit, points done when the run started, points done now.
    total: usize,
    done_at_start: usize,
    done: std::cell::Cell<usize>,
    unit: String,
}

impl Progress {
    fn new(cli: &SweepCli, (total, done): (usize, usize), already: &Done, shard: Option<(usize, usize)>) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = if cli.quiet || !terminal {
            indicatif::ProgressBar::hidden()
        } else {
            let bar =
                indicatif::ProgressBar::with_draw_target(Some(total as u64), indicatif::ProgressDrawTarget::stderr());
            let style = indicatif::ProgressStyle::with_template(
                "plan sweep {bar:30} {pos}/{len} points  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("a valid template");
            bar.set_style(style);
            bar
        };
        bar.set_position(done as u64);
        bar.reset_eta();
        let failed = already.values().filter(|r| r.exit_code != 0).count();
        // (counted among the points already done when resuming)
        let now = Instant::now();
        let lines = (!cli.quiet && !terminal).then(|| (cli.progress_every, std::cell::Cell::new(now)));
        let unit = shard.map_or_else(String::new, |(i, n)| format!(" (shard {i}/{n})"));
        let progress = Progress {
            bar,
            failed: std::cell::Cell::new(failed),
            lines,
            started: now,
            total,
            done_at_start: done,
            done: std::cell::Cell::new(done),
            unit,
        };
        progress.show_failed();
        progress
    }

    fn show_failed(&self) {
        self.bar.set_message(format!("{} failed", self.failed.get()));
    }

    fn record(&self, r: &PointResult) {
        if r.exit_code != 0 {
            self.failed.set(self.failed.get() + 1);
            self.show_failed();
        }
        self.done.set(self.done.get() + 1);
        self.bar.inc(1);
        self.tick();
    }

    /// Prints the progress line when one is due (no terminal, not quiet).
    fn tick(&self) {
        let Some((every, last)) = &self.lines else { return };
        if last.get().elapsed().as_secs_f64() < *every {
            return;
        }
        last.set(Instant::now());
        eprintln!("{}", self.line());
    }

    /// `plan sweep: 1200/20000 points (6.0 %), 9.8 points/s, ETA 28m35s, 3 failed`
    fn line(&self) -> String {
        let done = self.done.get();
        let rate = (done - self.done_at_start) as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        let left = self.total - done;
        let eta = if left == 0 {
            "0s".to_string()
        } else if rate > 0.0 {
            duration_text(left as f64 / rate)
        } else {
            "unknown".to_string()
        };
        let percent = if self.total == 0 { 100.0 } else { 100.0 * done as f64 / self.total as f64 };
        format!(
            "plan sweep{}: {done}/{} points ({percent:.1} %), {rate:.1} points/s, ETA {eta}, {} failed",
            self.unit,
            self.total,
            self.failed.get()
        )
    }

    /// A line on stderr that does not tear the bar.
    fn note(&self, line: &str) {
        self.bar.suspend(|| eprintln!("{line}"));
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Seconds as `1h02m03s`, `4m05s` or `6s`.
pub(super) fn duration_text(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, min, sec) => format!("{min}m{sec:02}s"),
        (h, min, sec) => format!("{h}h{min:02}m{sec:02}s"),
    }
}

/// What a worker's reader thread reports.
struct Worker {
    child: Child,
    stdin: Option<ChildStdin>,
    /// The points sent and not yet reported, in order.
    in_flight: VecDeque<usize>,
    /// The point it announced (`begin P`) and has not reported.
    current: Option<usize>,
    alive: bool,
    /// Whether it ever announced a point (a worker that dies before that failed to start).
    started: bool,
}

/// The worker processes and how to start more.
struct Pool<'a> {
    cli: &'a SweepCli,
    hash: &'a str,
    checked: &'a Checked,
    hashes: &'a Hashes,
    spawned: usize,
    /// Workers that died while solving a point (each point then went to a new worker).
    restarts: usize,
}

/// Workers that die before solving anything, in a row, before the sweep gives up.
const MAX_FAILED_STARTS: usize = 3;

/// How many workers may die solving one point (a crash, a signal sent to the worker alone, the
/// OOM killer) before it is recorded as `worker_died`: each death hands the point to a new one.
pub(super) const MAX_ATTEMPTS: usize = 3;

impl Pool<'_> {
    fn spawn(&mut self, index: usize, events: &mpsc::Sender<Event>) -> Result<Worker, AppError> {
        let cli = self.cli;
        let exe = std::env::current_exe().map_err(io_error("cannot find plan's own executable"))?;
        let mut command = Command::new(exe);
        command.arg("sweep").arg(&cli.spec).arg("--out-dir").arg(&cli.out_dir);
        command.arg("--worker").arg(format!("{}:{}", std::process::id(), self.hash));
        command.arg("--warm-start").arg(cli.warm_start.name());
        if let Some(k) = cli.warm_start_check {
            command.arg("--warm-start-check").arg(k.to_string());
        }
        if cli.no_trajectories {
            command.arg("--no-trajectories");
        }
        if let Some(t) = cli.max_seconds {
            command.arg("--max-seconds").arg(t.to_string());
        }
        let (child, stdin) =
            crate::cli::lines::spawn(&mut command, index, events).map_err(io_error("cannot start a sweep worker"))?;
        self.spawned += 1;
        Ok(Worker { child, stdin, in_flight: VecDeque::new(), current: None, alive: true, started: false })
    }

    /// Runs the chunks on `jobs` workers until every point is done or a signal stops it
    /// (`Some(exit code)`); every result is journaled as it arrives.
    fn drive(
        &mut self,
        jobs: usize,
        mut queue: VecDeque<Vec<usize>>,
        journal: &mut Journal,
        done: &mut Done,
        progress: &Progress,
        signals: &Signals,
    ) -> Result<Option<u8>, AppError> {
        if queue.is_empty() {
            return Ok(None);
        }
        let unit = done.len() + queue.iter().map(Vec::len).sum::<usize>();
        let (tx, rx) = mpsc::channel();
        let mut workers = Vec::new();
        for i in 0..jobs {
            workers.push(self.spawn(i, &tx)?);
        }
        let mut stopping = false;
        let mut fatal: Option<String> = None;
        let mut deaths: BTreeMap<usize, usize> = BTreeMap::new();
        let mut failed_starts = 0usize;
        loop {
            if !stopping {
                for w in workers.iter_mut().filter(|w| w.alive && w.in_flight.is_empty() && w.stdin.is_some()) {
                    match queue.pop_front() {
                        Some(chunk) => {
                            // The point before the chunk did not converge (its worker died on
                            // it): the worker must start the chunk cold, not re-solve it.
                            let after = chunk
                                .first()
                                .and_then(|p| p.checked_sub(1))
                                .filter(|q| done.get(q).is_some_and(|r| !r.converged))
                                .map_or_else(String::new, |q| format!(" failed={q}"));
                            let points = chunk.iter().map(usize::to_string).collect::<Vec<_>>().join(" ");
                            let line = format!("solve {points}{after}\n");
                            let sent = w.stdin.as_mut().is_some_and(|s| s.write_all(line.as_bytes()).is_ok());
                            w.in_flight = chunk.into();
                            if !sent {
                                w.stdin = None; // its reader will report it closed
                            }
                        }
                        None => w.stdin = None, // EOF: the worker ends
                    }
                }
            }
            if workers.iter().all(|w| !w.alive) {
                break;
            }
            if !stopping && let Some(_code) = signals.received() {
                stopping = true;
                for w in workers.iter_mut().filter(|w| w.alive) {
                    w.stdin = None;
                    let _ = plan::io::os::terminate(w.child.id());
                }
            }
            let event = match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(event) => event,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    // Records of slow points reach the disk within a second too.
                    journal.sync_if_due().map_err(io_error(journal.path().display()))?;
                    progress.tick();
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            match event {
                Event::Line(i, line) => {
                    let w = &mut workers[i];
                    if let Some(p) = line.strip_prefix("begin ") {
                        w.current = p.parse().ok();
                        w.started = true;
                        failed_starts = 0;
                    } else if let Some(message) = line.strip_prefix("fatal ") {
                        // The worker cannot go on (an output it cannot write): neither can the
                        // sweep; what is finished stays in the journal.
                        w.in_flight.clear();
                        if fatal.is_none() {
                            fatal = Some(message.to_string());
                        }
                        if !stopping {
                            stopping = true;
                            for w in workers.iter_mut().filter(|w| w.alive) {
                                w.stdin = None;
                                let _ = plan::io::os::terminate(w.child.id());
                            }
                        }
                    } else if let Some(json) = line.strip_prefix("done ") {
                        // A line cut short (the worker killed mid-write) is no record: the point
                        // is still `current`, and the worker's end records it.
                        let Ok(r) = serde_json::from_str::<PointResult>(json) else { continue };
                        if w.in_flight.front() == Some(&r.point) {
                            w.in_flight.pop_front();
                        }
                        w.current = None;
                        record(journal, signals, &r, done, unit)?;
                        progress.record(&r);
                        done.insert(r.point, r);
                    }
                }
                Event::Closed(i) => {
                    let w = &mut workers[i];
                    w.alive = false;
                    w.stdin = None;
                    let exit = w.child.wait().map_err(io_error("cannot wait for a sweep worker"))?;
                    // A worker that saw the same SIGINT as this process may end before this
                    // loop noticed the signal: it was stopped, it did not die.
                    stopping |= signals.received().is_some();
                    if stopping || w.in_flight.is_empty() {
                        continue;
                    }
                    if !w.started {
                        failed_starts += 1;
                        if failed_starts >= MAX_FAILED_STARTS {
                            return Err(AppError::Sweep(format!(
                                "{MAX_FAILED_STARTS} sweep workers in a row ended before solving a point ({exit}); \
                                 see their messages above"
                            )));
                        }
                    }
                    let mut rest: Vec<usize> = w.in_flight.drain(..).collect();
                    let current = w.current.take().filter(|p| rest.first() == Some(p));
                    if current.is_none() && w.started {
                        // Between two points: nothing was lost but time.
                        self.restarts += 1;
                        if !self.cli.quiet {
                            progress.note(&format!(
                                "plan sweep: a worker process ended between points ({exit}); its {} points go to a new worker",
                                rest.len()
                            ));
                        }
                    }
                    if let Some(p) = current {
                        // It died solving p (a crash, a signal sent to it alone, the OOM killer):
                        // p goes to a new worker, up to MAX_ATTEMPTS deaths; then it is recorded
                        // as worker_died, which is no result (--resume tries it again).
                        self.restarts += 1;
                        let count = deaths.entry(p).or_insert(0);
                        *count += 1;
                        if *count >= MAX_ATTEMPTS {
                            rest.remove(0);
                            let values = self.checked.spec.values(p).iter().map(cell).collect();
                            let message =
                                format!("the worker processes solving it ended {MAX_ATTEMPTS} times, last: {exit}");
                            let r = PointResult::failed(
                                p,
                                values,
                                status::WORKER_DIED,
                                message,
                                self.hashes.of(p).to_string(),
                            );
                            record(journal, signals, &r, done, unit)?;
                            progress.record(&r);
                            done.insert(p, r);
                        } else if !self.cli.quiet {
                            progress.note(&format!(
                                "plan sweep: the worker process solving point {p} ended ({exit}); point {p} goes to a new \
                                 worker (attempt {} of {MAX_ATTEMPTS})",
                                *count + 1
                            ));
                        }
                    }
                    if !rest.is_empty() {
                        queue.push_front(rest);
                    }
                    if !queue.is_empty() {
                        let replacement = self.spawn(i, &tx)?;
                        workers[i] = replacement;
                    }
                }
            }
        }
        if let Some(message) = fatal {
            journal.sync().map_err(io_error(journal.path().display()))?;
            return Err(AppError::Usage(format!(
                "{message}; the sweep stopped, the {} finished points are kept: fix it and run the same command with --resume",
                done.len()
            )));
        }
        Ok(if stopping { signals.received() } else { None })
    }
}
