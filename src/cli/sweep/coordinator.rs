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
use plan::io::sweep::record::{self, PointResult, status, trajectory_name};
use plan::io::sweep::spec::{chunks, render, shard_points};

use crate::cli::error::AppError;
use crate::cli::lines::Event;
use crate::cli::signals::Signals;
use crate::cli::sweep::{Checked, SweepCli, WarmStart, check, describe_difference};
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
    // 1. Everything is checked before anything is solved or written.
    let (checked, hashes) = check(&cli.spec, cli.quiet, &signals)?;
    let total = checked.spec.points();
    let mine = shard.map_or(0..total, |(i, n)| shard_points(total, i, n));
    let layout = Layout::new(&cli.out_dir, shard);
    let manifest = Manifest {
        plan_sweep_manifest: FORMAT,
        spec: checked.canonical.clone(),
        spec_hash: checked.spec_hash.clone(),
        points: total,
        shards: shard.map(|(_, n)| n),
        warm_start: cli.warm_start.name().to_string(),
        trajectories: !cli.no_trajectories,
        max_seconds: cli.max_seconds,
    };
    let header = Header { plan_sweep_journal: FORMAT, manifest, shard: shard.map(|(i, n)| [i, n]) };
    let (mut journal, mut done, notes, _lock) =
        open_journal(cli, &layout, &header, &hashes, mine.clone(), shard_from_slurm)?;
    if !cli.quiet {
        for note in &notes {
            eprintln!("plan sweep: {note}");
        }
    }
    // 2. Solve what is missing.
    let pending: VecDeque<Vec<usize>> = chunks(total)
        .into_iter()
        .filter(|c| c.start >= mine.start && c.end <= mine.end)
        .map(|c| c.filter(|p| !done.contains_key(p)).collect::<Vec<_>>())
        .filter(|c| !c.is_empty())
        .collect();
    let to_solve: usize = pending.iter().map(Vec::len).sum();
    let progress = Progress::new(cli.quiet, mine.len() as u64, (mine.len() - to_solve) as u64, &done);
    let solve_started = Instant::now();
    let jobs = cli.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let mut pool = Pool { cli, hash: &checked.spec_hash, checked: &checked, hashes: &hashes, spawned: 0 };
    let stopped = pool.drive(jobs.min(pending.len()).max(1), pending, &mut journal, &mut done, &progress, &signals)?;
    journal.sync().map_err(io_error(journal.path().display()))?;
    progress.finish();
    let solved_now = done.len() - (mine.len() - to_solve);
    let rate = solved_now as f64 / solve_started.elapsed().as_secs_f64().max(1e-9);
    if let Some(code) = stopped {
        let name = if code == crate::cli::verdict::EXIT_INTERRUPTED { "SIGINT" } else { "SIGTERM" };
        let left = mine.len() - done.len();
        eprintln!(
            "plan sweep: interrupted by {name}: {} of {} points done, {left} left; the same command with --resume solves only those",
            done.len(),
            mine.len()
        );
        return Ok(ExitCode::from(code));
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
    });
    let tallies: Vec<Tally> = rows.iter().map(Tally::from).collect();
    let options = (cli.warm_start.name(), !cli.no_trajectories);
    let summary = sweep_json(&checked, cli, options, shard.map(|s| (s, mine.clone())), &tallies, timing);
    let keys = checked.spec.keys();
    publish(&layout, |w| record::write_results(w, &keys, cli.warm_start == WarmStart::Neighbour, &rows), &summary)?;
    let code = exit_code(&tallies);
    if !cli.quiet {
        eprintln!("{}", summary_line(&tallies, shard, &layout.results, started.elapsed(), Some(rate)));
    }
    Ok(ExitCode::from(code))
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
        }
    }
}

/// 0 when every point's exit code is 0, else 1.
pub(super) fn exit_code(rows: &[Tally]) -> u8 {
    if rows.iter().all(|r| r.exit_code == 0) { EXIT_OK } else { EXIT_NOT_CONVERGED }
}

/// The one line on stderr at the end: counts, failures by status, collisions, where, how fast.
pub(super) fn summary_line(
    rows: &[Tally],
    shard: Option<(usize, usize)>,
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
         {collisions} whose exact path enters an obstacle; {} in {:.1} s{}",
        rows.len(),
        rows.len() - converged,
        results.display(),
        elapsed.as_secs_f64(),
        rate.map_or_else(String::new, |r| format!(" ({r:.1} points/s solved)"))
    )
}

/// An exclusive lock on the unit's journal for the whole run: two runs of one unit at once
/// would solve every point twice.
fn lock(journal: &Path) -> Result<std::fs::File, AppError> {
    let file = std::fs::File::open(journal).map_err(io_error(journal.display()))?;
    if !plan::io::os::try_lock(&file).map_err(io_error(journal.display()))? {
        return Err(AppError::Usage(format!(
            "{}: another plan sweep is running on it; wait for it, or stop it and use --resume",
            journal.display()
        )));
    }
    Ok(file)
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
    hashes: &[String],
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
        let journal = Journal::create(&layout.journal, header)
            .map_err(|e| usage(format!("--out-dir: cannot create the journal {}: {e}", layout.journal.display())))?;
        let lock = lock(&layout.journal)?;
        return Ok((journal, Done::new(), notes, lock));
    }
    if !cli.resume {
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
    if header.manifest.create(&layout.dir)?.is_some_and(|m| m != header.manifest) {
        unreachable!("checked above");
    }
    if let Some((line, count)) = recovered.dropped {
        notes.push(format!(
            "{}: line {line} is torn or damaged (an interrupted write); it and the {} after it are redone",
            layout.journal.display(),
            count - 1
        ));
    }
    let mut done = Done::new();
    let (mut redo, mut died) = (0usize, 0usize);
    for r in recovered.records {
        if !mine.contains(&r.point) {
            continue;
        }
        if r.status == status::WORKER_DIED {
            // A crash or the OOM killer says nothing about the point: it gets another try.
            died += 1;
            done.remove(&r.point);
            continue;
        }
        if r.problem_hash != hashes[r.point] {
            return Err(usage(format!(
                "--resume: point {}'s problem changed since it was solved (problem_hash {} then, {} now: a file the \
                 config reads, such as initial_guess.from_csv, changed); choose another --out-dir",
                r.point, r.problem_hash, hashes[r.point]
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
    if died > 0 {
        notes.push(format!("{died} points whose worker process died are solved again"));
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
    let Ok(entries) = std::fs::read_dir(&layout.trajectories) else { return };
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
    (warm_start, trajectories): (&str, bool),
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
    let shard = shard.map_or(serde_json::Value::Null, |((i, n), range)| {
        serde_json::json!({"index": i, "count": n, "first_point": range.start, "points": range.len()})
    });
    serde_json::json!({
        "plan_sweep": 1,
        "spec_file": cli.spec.display().to_string(),
        "spec": checked.canonical,
        "spec_hash": checked.spec_hash,
        "base_config": checked.spec.config.display().to_string(),
        "keys": checked.spec.keys(),
        "points": checked.spec.points(),
        "shard": shard,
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
    })
}

/// The progress bar on a terminal (hidden otherwise, and with -q).
struct Progress {
    bar: indicatif::ProgressBar,
    failed: std::cell::Cell<usize>,
}

impl Progress {
    fn new(quiet: bool, total: u64, done: u64, already: &Done) -> Progress {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            indicatif::ProgressBar::hidden()
        } else {
            let bar = indicatif::ProgressBar::with_draw_target(Some(total), indicatif::ProgressDrawTarget::stderr());
            let style = indicatif::ProgressStyle::with_template(
                "plan sweep {bar:30} {pos}/{len} points  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("a valid template");
            bar.set_style(style);
            bar
        };
        bar.set_position(done);
        bar.reset_eta();
        let failed = already.values().filter(|r| r.exit_code != 0).count();
        // (counted among the points already done when resuming)
        let progress = Progress { bar, failed: std::cell::Cell::new(failed) };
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
        self.bar.inc(1);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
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
    hashes: &'a [String],
    spawned: usize,
}

/// Workers that die before solving anything, in a row, before the sweep gives up.
const MAX_FAILED_STARTS: usize = 3;

/// How often a point is handed to a new worker after its worker was stopped by a signal of its
/// own, before it is recorded as `worker_died`.
const MAX_REQUEUES: usize = 3;

impl Pool<'_> {
    fn spawn(&mut self, index: usize, events: &mpsc::Sender<Event>) -> Result<Worker, AppError> {
        let cli = self.cli;
        let exe = std::env::current_exe().map_err(io_error("cannot find plan's own executable"))?;
        let mut command = Command::new(exe);
        command.arg("sweep").arg(&cli.spec).arg("--out-dir").arg(&cli.out_dir);
        command.arg("--worker").arg(format!("{}:{}", std::process::id(), self.hash));
        command.arg("--warm-start").arg(cli.warm_start.name());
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
        let (tx, rx) = mpsc::channel();
        let mut workers = Vec::new();
        for i in 0..jobs {
            workers.push(self.spawn(i, &tx)?);
        }
        let mut stopping = false;
        let mut fatal: Option<String> = None;
        let mut requeued: BTreeMap<usize, usize> = BTreeMap::new();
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
                        journal.append(&r).map_err(io_error(journal.path().display()))?;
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
                    // Ended at a signal of its own (SIGINT/SIGTERM sent to it alone): it reported
                    // nothing for its point, which is solved again by a new worker.
                    let mut signalled = matches!(exit.code(), Some(130 | 143));
                    if signalled && let Some(p) = w.current {
                        // Not forever: a point whose workers keep being stopped counts as a death.
                        let count = requeued.entry(p).or_insert(0);
                        *count += 1;
                        signalled = *count < MAX_REQUEUES;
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
                    if let Some(p) = w.current.take()
                        && rest.first() == Some(&p)
                        && !signalled
                    {
                        // The point it was solving killed it: recorded, and the sweep goes on.
                        rest.remove(0);
                        let values = self.checked.spec.values(p).iter().map(render).collect();
                        let message = format!("the worker process solving it ended: {exit}");
                        let r = PointResult::failed(p, values, status::WORKER_DIED, message, self.hashes[p].clone());
                        journal.append(&r).map_err(io_error(journal.path().display()))?;
                        progress.record(&r);
                        done.insert(p, r);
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
