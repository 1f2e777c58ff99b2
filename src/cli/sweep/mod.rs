//! `plan sweep`: its command line, the checks before any solve (the spec, every point's config,
//! the output directory), and the choice between a sweep run (`coordinator`, which starts the
//! `worker` processes) and `--merge` (`merge`).

mod coordinator;
mod merge;
mod worker;

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;

use plan::io::config::Base;
use plan::io::sweep::spec::{Spec, describe};

use crate::cli::error::AppError;
use crate::cli::signals::Signals;

const AFTER_HELP: &str = "\
Exit codes:
  0  every point converged and met what a single run of it must meet (its exit_code is 0)
  1  some point did not (see its status and exit_code in results.csv); the sweep went on
  2  bad spec, a point whose overrides make the config invalid (nothing solved, nothing written),
     a bad flag, an --out-dir that holds another sweep, --resume against a changed spec;
     or the sweep could not go on (an output or the journal it cannot write, workers that
     cannot start): the finished points are kept for --resume
  5  unfinished: the worker process solving some point died three times (a crash, a signal,
     the OOM killer), so results.csv is not written; --resume tries those points again.
     With --merge: shards are missing or unfinished; the message names them
  130, 143  stopped by SIGINT / SIGTERM: the finished points are kept; --resume solves the rest

Outputs in DIR: results.csv (one row per point, in point order), trajectories/NNNNNN.csv
(byte-identical to `plan --config BASE --set KEY=VALUE ...` of that point), sweep.json (the
spec, its hash, counts by status, timings), journal (the record that makes --resume work),
manifest.json (the spec and options every later run into DIR must match).
With --shard I/N (or in a Slurm array task): shards/I.csv, shards/I.json, shards/I.journal.

Examples:
  plan sweep sweep.toml --out-dir runs/w
  plan sweep sweep.toml --out-dir runs/w --resume           # after Ctrl-C, a kill or a crash
  sbatch --array=0-3 examples/slurm/sweep.sbatch sweep.toml runs/w
  plan sweep sweep.toml --out-dir runs/w --merge

docs/sweeps.md documents the spec, every column and the Slurm recipe.";

/// Exit code of a sweep that is not finished: points whose worker died (retried by --resume),
/// or with --merge, shards missing or unfinished (named).
pub(crate) const EXIT_UNFINISHED: u8 = 5;

/// Seconds between progress lines when stderr is not a terminal (a Slurm output file, nohup).
pub(crate) const PROGRESS_EVERY: f64 = 30.0;

/// Solve every point of a sweep spec: one resumable job, on one machine (--jobs worker
/// processes) or as shards of a Slurm array.
#[derive(Debug, Parser)]
#[command(name = "plan sweep", about, long_about = None, after_help = AFTER_HELP)]
pub(crate) struct SweepCli {
    /// The sweep spec (TOML): `config` (the base config, relative to the spec), then any of
    /// [grid] (cartesian product, last key fastest), [zip] (equal-length lists varied together)
    /// and [random] (count, seed, KEY = { uniform = [a, b] } | { normal = [mean, sd] } |
    /// { choice = [...] }); keys and values mean what `--set KEY=VALUE` means.
    #[arg(value_name = "SPEC.toml")]
    spec: PathBuf,

    /// Directory for results.csv, trajectories/, sweep.json and the journal (created if missing).
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,

    /// Worker processes (each solves many points in one process). Default: the number of cores.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=4096))]
    jobs: Option<u32>,

    /// Solve only shard I of N (0 <= I < N; whole chunks of 16 consecutive points) and write
    /// DIR/shards/I.csv. Default inside a Slurm array task: I = SLURM_ARRAY_TASK_ID -
    /// SLURM_ARRAY_TASK_MIN, N = SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "I/N", value_parser = parse_shard, conflicts_with = "merge")]
    shard: Option<(usize, usize)>,

    /// Continue the sweep in DIR: solve only the points its journal does not hold (a torn last
    /// record is redone). Refused when the spec or the options changed. Starts afresh when DIR
    /// holds no sweep yet.
    #[arg(long, conflicts_with = "merge")]
    resume: bool,

    /// Build DIR/results.csv and DIR/sweep.json from the finished shards in DIR/shards (their
    /// CRC-checked journals; every trajectory verified); refused with the missing shard numbers.
    #[arg(long)]
    merge: bool,

    /// `neighbour`: start each point from the solution of the point before it when that one
    /// converged, is in the same chunk and differs in exactly one swept key (results.csv gains
    /// `start` and `warm_from`). It may land in another local optimum than a cold start.
    #[arg(long, value_name = "MODE", value_enum, default_value = "none", conflicts_with = "merge")]
    warm_start: WarmStart,

    /// With `--warm-start neighbour`: solve about one warm-started point in K cold as well (a
    /// separate solve that changes nothing of the point's result or trajectory; the points are
    /// picked by a fixed hash of the point number, so shards and a single run pick the same)
    /// and record whether the warm start left the cold optimum (results.csv's
    /// `cold_check_cost`, `cold_check_position_difference`, `left_cold_optimum`; sweep.json's
    /// `warm_start_check`; the summary line). Default 10 with `--warm-start neighbour`; 0: no
    /// cold solves.
    #[arg(long, value_name = "K", conflicts_with = "merge")]
    warm_start_check: Option<usize>,

    /// Do not write trajectories/ (results.csv and sweep.json only).
    #[arg(long, conflicts_with = "merge")]
    no_trajectories: bool,

    /// Time budget per point, in seconds of wall time, as `plan --max-seconds` (a point that
    /// runs out is recorded as max_cpu_time, exit code 1).
    #[arg(long, value_name = "T", value_parser = crate::cli::args::parse_positive, conflicts_with = "merge")]
    max_seconds: Option<f64>,

    /// Print nothing on stderr but errors (no progress bar or lines, no summary line).
    #[arg(long, short)]
    quiet: bool,

    /// When stderr is not a terminal (a Slurm output file, nohup), print a progress line every
    /// T seconds: points done, rate, ETA, failures (while validating: points validated).
    #[arg(long, value_name = "T", default_value_t = PROGRESS_EVERY, value_parser = crate::cli::args::parse_positive)]
    progress_every: f64,

    /// Internal: run as a worker of the coordinator with this pid (spec hash after the colon).
    #[arg(long, hide = true, value_name = "PID:HASH")]
    worker: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum WarmStart {
    None,
    Neighbour,
}

/// `--warm-start-check`'s default with `--warm-start neighbour`.
pub(crate) const WARM_START_CHECK_EVERY: usize = 10;

impl SweepCli {
    /// The effective `--warm-start-check`: K with `--warm-start neighbour` (default
    /// [`WARM_START_CHECK_EVERY`]), 0 without warm starts.
    pub(crate) fn warm_start_check(&self) -> Result<usize, AppError> {
        match (self.warm_start, self.warm_start_check) {
            (WarmStart::Neighbour, k) => Ok(k.unwrap_or(WARM_START_CHECK_EVERY)),
            (WarmStart::None, None | Some(0)) => Ok(0),
            (WarmStart::None, Some(k)) => Err(AppError::Usage(format!(
                "--warm-start-check {k} checks warm starts, and there are none without --warm-start neighbour; \
                 add --warm-start neighbour or drop --warm-start-check"
            ))),
        }
    }
}

/// Whether `--warm-start-check K` solves warm-started point `p` cold as well: about one point in
/// K, picked by a fixed mix of the point number (splitmix64) rather than `p % K`, which would
/// line up with a grid's rows (a row of 10 values and K = 10 would pick only the rows' first
/// points, which start cold).
pub(crate) fn cold_checked(p: usize, every: usize) -> bool {
    if every == 0 {
        return false;
    }
    let mut z = (p as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    z.is_multiple_of(every as u64)
}

impl WarmStart {
    fn name(self) -> &'static str {
        match self {
            WarmStart::None => "none",
            WarmStart::Neighbour => "neighbour",
        }
    }
}

fn parse_shard(arg: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{arg}` is not I/N with 0 <= I < N (e.g. 0/4)");
    let (i, n) = arg.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || i >= n { Err(bad()) } else { Ok((i, n)) }
}

/// The shard of a Slurm array task, from its environment (`None` outside one).
fn slurm_shard(var: impl Fn(&str) -> Option<String>) -> Result<Option<(usize, usize)>, AppError> {
    let Some(id) = var("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
    let number = |name: &str| -> Result<usize, AppError> {
        let text = var(name).ok_or_else(|| {
            AppError::Usage(format!("SLURM_ARRAY_TASK_ID is set but {name} is not; give --shard I/N instead"))
        })?;
        text.trim().parse().map_err(|_| AppError::Usage(format!("{name}={text} is not a whole number")))
    };
    let id_number: usize =
        id.trim().parse().map_err(|_| AppError::Usage(format!("SLURM_ARRAY_TASK_ID={id} is not a whole number")))?;
    let (min, count) = (number("SLURM_ARRAY_TASK_MIN")?, number("SLURM_ARRAY_TASK_COUNT")?);
    // A stepped or sparse array (--array=0-9:2, --array=1,5) has MAX - MIN + 1 != COUNT.
    if let Some(max) = var("SLURM_ARRAY_TASK_MAX").and_then(|m| m.trim().parse::<usize>().ok())
        && max.checked_sub(min).map(|d| d + 1) != Some(count)
    {
        return Err(AppError::Usage(format!(
            "SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_MAX={max} and SLURM_ARRAY_TASK_COUNT={count} are not a \
             contiguous array; submit --array=A-B (without a step), or give --shard I/N"
        )));
    }
    match id_number.checked_sub(min) {
        Some(index) if index < count => Ok(Some((index, count))),
        _ => Err(AppError::Usage(format!(
            "SLURM_ARRAY_TASK_ID={id_number} is not within SLURM_ARRAY_TASK_MIN={min} .. MIN + SLURM_ARRAY_TASK_COUNT={count}; \
             submit a contiguous array (sbatch --array=0-K) or give --shard I/N"
        ))),
    }
}

/// The spec, its canonical form and hash: what `check` found valid before any solve or write.
pub(crate) struct Checked {
    pub(crate) spec: Spec,
    pub(crate) canonical: serde_json::Value,
    pub(crate) spec_hash: String,
    /// The base config's resolved path (symbolic links and `..` resolved): what `--resume`
    /// compares, not the spelling of `config =`.
    pub(crate) base_config: String,
}

/// The problem hash of each point of a unit (a shard validates only its own points).
pub(crate) struct Hashes {
    first: usize,
    hashes: Vec<String>,
}

impl Hashes {
    /// Point `p`'s problem hash (empty for a point outside the unit).
    pub(crate) fn of(&self, p: usize) -> &str {
        p.checked_sub(self.first).and_then(|i| self.hashes.get(i)).map_or("", String::as_str)
    }
}

/// Most invalid points named one by one in the error.
const INVALID_SHOWN: usize = 5;

/// A difference between a run and the sweep its directory holds, in the words of the flags.
pub(crate) fn describe_difference(d: &plan::io::sweep::journal::Difference) -> String {
    use plan::io::sweep::journal::Difference;
    match d {
        Difference::Spec(text) => text.clone(),
        Difference::BaseConfig(config) => format!("the base config {config} changed since the sweep started"),
        Difference::ConfigPath { was, now } => format!("config: was {was}, now {now} (another base config file)"),
        Difference::WarmStart { was, now } => format!("--warm-start was {was}, now {now}"),
        Difference::WarmStartCheck { was, now } => format!("--warm-start-check was {was}, now {now}"),
        Difference::Trajectories { was, now } => {
            let how = |t: bool| if t { "without --no-trajectories" } else { "with --no-trajectories" };
            format!("it was run {}, now {}", how(*was), how(*now))
        }
        Difference::MaxSeconds { was, now } => {
            let show = |t: Option<f64>| t.map_or("no --max-seconds".to_string(), |t| format!("--max-seconds {t}"));
            format!("it was run with {}, now {}", show(*was), show(*now))
        }
        Difference::Shards { was, now } => {
            let show = |n: Option<usize>| n.map_or("whole (no shards)".to_string(), |n| format!("in {n} shards"));
            format!("it was run {}, now {}", show(*was), show(*now))
        }
    }
}

/// Points above which validation says it is under way (it takes ~40 µs a point).
const VALIDATION_NOTE: usize = 200_000;

/// The spec's base config, read and parsed; its errors name the spec's `config` key.
pub(crate) fn load_base(spec_path: &Path, spec: &Spec) -> Result<Base, AppError> {
    use plan::io::config::ConfigError;
    let name = format!("{}: config = {:?}", spec_path.display(), spec.config_as_written);
    Base::load(&spec.config).map_err(|e| match e {
        ConfigError::Read { path, source } => AppError::Usage(format!(
            "{name}: cannot read {}: {source}; name a readable config file, relative to the spec",
            path.display()
        )),
        ConfigError::IsDirectory { path } => {
            AppError::Usage(format!("{name}: {} is a directory; name a config file", path.display()))
        }
        e => AppError::Usage(format!("{name}: {e}")),
    })
}

/// Loads the spec and its base config, and validates the points of the unit `unit(points)`
/// returns (its config, then once per distinct set of Ipopt options, that Ipopt accepts them);
/// returns each point's problem hash. A shard validates only its own points. SIGINT or SIGTERM
/// ends it with nothing written. Unless quiet, a line every `progress_every` seconds says how far
/// it is.
fn check(
    spec_path: &Path,
    (quiet, progress_every): (bool, f64),
    signals: &Signals,
    unit: impl FnOnce(usize) -> std::ops::Range<usize>,
) -> Result<(Checked, Hashes), AppError> {
    let spec = Spec::load(spec_path)?;
    let points = unit(spec.points());
    let what = if points.len() == spec.points() { String::new() } else { format!(" (of {})", spec.points()) };
    if !quiet && points.len() > VALIDATION_NOTE {
        eprintln!("plan sweep: validating {} points{what} before solving any…", points.len());
    }
    let base = load_base(spec_path, &spec)?;
    let canonical = spec.canonical();
    let spec_hash = plan::io::sweep::spec::spec_hash(&canonical, &base.canonical());
    let base_config = std::fs::canonicalize(&spec.config).unwrap_or_else(|_| spec.config.clone()).display().to_string();
    let keys = spec.keys();
    let mut hashes = Vec::with_capacity(points.len());
    let mut invalid = Vec::new();
    let mut invalid_count = 0usize;
    // Ipopt's verdict on each distinct set of options (`None`: accepted), probed once.
    let mut option_verdicts: Vec<(String, Option<String>)> = Vec::new();
    let started = std::time::Instant::now();
    let mut last_line = started;
    for p in points.clone() {
        if p % 1024 == 0 {
            if let Some(code) = signals.received() {
                return Err(AppError::Interrupted(code));
            }
            if !quiet && last_line.elapsed().as_secs_f64() >= progress_every {
                last_line = std::time::Instant::now();
                let done = p - points.start;
                let rate = done as f64 / started.elapsed().as_secs_f64().max(1e-9);
                let eta = (points.len() - done) as f64 / rate.max(1e-9);
                eprintln!(
                    "plan sweep: validated {done}/{} points{what}, {rate:.0} points/s, ETA {}",
                    points.len(),
                    coordinator::duration_text(eta)
                );
            }
        }
        match base.with(&spec.overrides(p)) {
            Ok(loaded) => {
                hashes.push(loaded.problem_hash());
                // A single run would exit 2 for an option Ipopt rejects.
                let options = format!("{:?}", loaded.solver());
                let verdict = match option_verdicts.iter().find(|(o, _)| *o == options) {
                    Some((_, verdict)) => verdict.clone(),
                    None => {
                        let verdict = plan::solver::probe_settings(loaded.solver()).err().map(|e| e.to_string());
                        option_verdicts.push((options, verdict.clone()));
                        verdict
                    }
                };
                if let Some(e) = verdict {
                    invalid_count += 1;
                    if invalid.len() < INVALID_SHOWN {
                        invalid.push(format!("point {p} ({}): {e}", describe(&keys, &spec.values(p))));
                    }
                }
            }
            Err(e) => {
                invalid_count += 1;
                hashes.push(String::new());
                if invalid.len() < INVALID_SHOWN {
                    invalid.push(format!("point {p} ({}): {e}", describe(&keys, &spec.values(p))));
                }
            }
        }
    }
    if invalid_count > 0 {
        let more = invalid_count.saturating_sub(invalid.len());
        let tail = if more > 0 { format!("\n  … and {more} more") } else { String::new() };
        return Err(AppError::Usage(format!(
            "{}: {invalid_count} of {} points make the config invalid; nothing was solved or written:\n  {}{tail}",
            spec_path.display(),
            points.len(),
            invalid.join("\n  ")
        )));
    }
    Ok((Checked { spec, canonical, spec_hash, base_config }, Hashes { first: points.start, hashes }))
}

/// Runs `plan sweep` (`args` without the program name and the word `sweep`).
pub(crate) fn run(args: impl IntoIterator<Item = OsString>) -> Result<ExitCode, AppError> {
    let cli = parse(args)?;
    if let Some(worker) = &cli.worker {
        return worker::run(&cli, worker);
    }
    if cli.merge {
        return merge::run(&cli);
    }
    let (shard, from_slurm) = match cli.shard {
        Some(shard) => (Some(shard), false),
        None => {
            let shard = slurm_shard(|name| std::env::var(name).ok())?;
            (shard, shard.is_some())
        }
    };
    coordinator::run(&cli, shard, from_slurm)
}

fn parse(args: impl IntoIterator<Item = OsString>) -> Result<SweepCli, AppError> {
    crate::cli::args::parse_as(std::iter::once(OsString::from("plan sweep")).chain(args))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cold_check_picks_about_one_point_in_k_and_not_by_rows() {
        assert!((0..1000).all(|p| cold_checked(p, 1)) && !(0..1000).any(|p| cold_checked(p, 0)));
        let picked = (0..100_000).filter(|&p| cold_checked(p, 10)).count();
        assert!((9_000..11_000).contains(&picked), "{picked} of 100000");
        // Rows of 10 (a grid whose fastest key has 10 values): every position in a row is picked.
        for column in 0..10 {
            let n = (0..10_000).filter(|r| cold_checked(10 * r + column, 10)).count();
            assert!((700..1300).contains(&n), "column {column}: {n} of 10000 rows");
        }
    }

    #[test]
    fn shards_parse_and_slurm_arrays_map_to_shards() {
        assert_eq!(parse_shard("1/4"), Ok((1, 4)));
        assert!(parse_shard("4/4").is_err() && parse_shard("0/0").is_err() && parse_shard("x").is_err());
        let env = |id: &'static str, min: &'static str, count: &'static str| {
            move |name: &str| match name {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_MIN" => Some(min.to_string()),
                "SLURM_ARRAY_TASK_COUNT" => Some(count.to_string()),
                _ => None,
            }
        };
        assert_eq!(slurm_shard(env("5", "4", "4")).unwrap(), Some((1, 4)));
        assert_eq!(slurm_shard(|_| None).unwrap(), None);
        let message = slurm_shard(env("9", "0", "4")).err().unwrap().to_string();
        assert!(message.contains("SLURM_ARRAY_TASK_ID=9 is not within"), "{message}");
    }
}
