//! `--jobs N`: the starts of a multi-start or global plan solved on N worker processes (Ipopt
//! with MUMPS is not thread-safe), each a `plan` of its own started with the run's command line
//! and a hidden `--start-worker`, so that it validates the same config the same way.
//!
//! Protocol, one line each way (as `plan sweep`'s workers): the run writes `config LEN` and the
//! config's LEN bytes once (the text it read, so standard input works too), then `start I R`
//! (solve start I with R seconds of the budget left, `-` for none) or `quit`; the worker
//! answers `done I HEX` (the `StartRun`, `io::start_wire`), `none I` (the budget was spent before
//! it began) or `error I` (the solve failed: the run solves start I itself to report the error
//! exactly as `--jobs 1` would). A worker dies with its run (PR_SET_PDEATHSIG).
//!
//! Every start is solved by the same code from the same guess whichever process solves it, and
//! the strategy takes the results in start order, so the plan does not depend on N (tested
//! byte for byte); only `timing` differs.

use std::ffi::OsString;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, ExitCode};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use plan::io::config::{self, Source};
use plan::io::start_wire;
use plan::model::dimension::{Dim, Geometry};
use plan::model::problem::Problem;
use plan::model::union::Union;
use plan::strategy::{InProcess, SolveRequest, StartRun, StartRunner, Starts, is_last, run_start};

use crate::cli::args::Cli;
use crate::cli::error::AppError;
use crate::cli::lines::Event;
use crate::cli::signals::Signals;

/// Runs a plan's starts on worker processes (`--jobs`).
pub(crate) struct Workers<'a> {
    pub(crate) jobs: usize,
    /// The run's command line after the program name.
    pub(crate) args: &'a [OsString],
    pub(crate) source: &'a Source,
    /// `config::problem_hash` of the run's problem: a worker that validates another problem
    /// (an `initial_guess.from_csv` file changed meanwhile) refuses to solve.
    pub(crate) problem_hash: &'a str,
    pub(crate) signals: &'a Signals,
}

struct Worker {
    child: Child,
    stdin: Option<ChildStdin>,
    /// The start it is solving.
    current: Option<usize>,
    alive: bool,
}

impl Worker {
    fn send(&mut self, line: &str) -> bool {
        match &mut self.stdin {
            Some(stdin) => stdin.write_all(line.as_bytes()).and_then(|()| stdin.flush()).is_ok(),
            None => false,
        }
    }
}

fn worker_error(message: String) -> AppError {
    AppError::Workers(message)
}

impl Workers<'_> {
    fn spawn(&self, index: usize, events: &mpsc::Sender<Event>) -> Result<Worker, AppError> {
        let exe = std::env::current_exe()
            .map_err(|e| worker_error(format!("--jobs: cannot find plan's own executable: {e}")))?;
        let mut command = Command::new(exe);
        command.arg("--start-worker").arg(format!("{}:{}", std::process::id(), self.problem_hash));
        command.args(self.args);
        let (child, stdin) = crate::cli::lines::spawn(&mut command, index, events)
            .map_err(|e| worker_error(format!("--jobs: cannot start a worker process: {e}")))?;
        let mut worker = Worker { child, stdin, current: None, alive: true };
        let text = self.source.text();
        if !worker.send(&format!("config {}\n{text}", text.len())) {
            worker.alive = false;
        }
        Ok(worker)
    }
}

/// Ends every worker: `quit` for the idle ones, SIGTERM for those still solving, then waits.
fn shut_down(workers: &mut [Worker]) {
    for w in workers.iter_mut() {
        if w.current.is_some() {
            let _ = plan::io::os::terminate(w.child.id());
        } else {
            w.send("quit\n");
        }
        w.stdin = None;
    }
    for w in workers.iter_mut() {
        let _ = w.child.wait();
    }
}

impl<const D: usize> StartRunner<D> for Workers<'_>
where
    Dim<D>: Geometry<D>,
{
    type Error = AppError;

    fn run(
        &mut self,
        problem: &Problem<D>,
        obstacles: &Union<D>,
        starts: &Starts<D>,
        request: &SolveRequest<'_>,
    ) -> Result<Vec<Option<StartRun<D>>>, AppError> {
        let n = starts.guesses.len();
        let jobs = self.jobs.min(n);
        if jobs <= 1 {
            return Ok(InProcess.run(problem, obstacles, starts, request)?);
        }
        let (events, received) = mpsc::channel();
        let mut workers = Vec::with_capacity(jobs);
        for i in 0..jobs {
            match self.spawn(i, &events) {
                Ok(w) => workers.push(w),
                Err(e) => {
                    shut_down(&mut workers);
                    return Err(e);
                }
            }
        }
        drop(events);
        let result = self.drive(&mut workers, &received, problem, obstacles, starts, request);
        shut_down(&mut workers);
        result
    }
}

impl Workers<'_> {
    /// Hands out the starts in order to idle workers until each has an answer, one stopped or
    /// timed out, or a signal came; the answers in start order up to the first missing one.
    fn drive<const D: usize>(
        &self,
        workers: &mut [Worker],
        received: &mpsc::Receiver<Event>,
        problem: &Problem<D>,
        obstacles: &Union<D>,
        starts: &Starts<D>,
        request: &SolveRequest<'_>,
    ) -> Result<Vec<Option<StartRun<D>>>, AppError>
    where
        Dim<D>: Geometry<D>,
    {
        let n = starts.guesses.len();
        // Per start: what its worker answered (`Err(())`: its solve failed there).
        let mut answers: Vec<Option<Result<Option<StartRun<D>>, ()>>> = vec![None; n];
        let mut next = 0;
        let mut handing_out = true;
        let mut forwarded = false;
        loop {
            if self.signals.received().is_some() {
                handing_out = false;
                if !forwarded {
                    // A SIGTERM sent to this process alone reaches the workers too (a SIGINT from
                    // the terminal already reached its whole process group).
                    forwarded = true;
                    for w in workers.iter().filter(|w| w.alive && w.current.is_some()) {
                        let _ = plan::io::os::terminate(w.child.id());
                    }
                }
            }
            if handing_out {
                for w in workers.iter_mut().filter(|w| w.alive && w.current.is_none()) {
                    // No start begins once the budget is spent; start 0 always begins.
                    if next >= n || (next > 0 && request.out_of_time()) {
                        handing_out = false;
                        break;
                    }
                    let remaining = request.remaining().map_or("-".to_string(), |r| r.as_secs_f64().to_string());
                    if w.send(&format!("start {next} {remaining}\n")) {
                        w.current = Some(next);
                        next += 1;
                    } else {
                        w.alive = false;
                    }
                }
            }
            if !workers.iter().any(|w| w.current.is_some()) {
                if handing_out && next < n && self.signals.received().is_none() {
                    return Err(worker_error(format!(
                        "--jobs: no worker process is left to solve start {next}; --jobs 1 solves every start in this process"
                    )));
                }
                break;
            }
            let event = match received.recv_timeout(Duration::from_millis(50)) {
                Ok(event) => event,
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            match event {
                Event::Line(w, line) => {
                    let (i, answer) = parse_answer(&line)?;
                    if workers[w].current != Some(i) {
                        return Err(worker_error(format!("--jobs: a worker answered for start {i}, not its own")));
                    }
                    workers[w].current = None;
                    let answer = match answer {
                        Answer::Done(run) => Ok(Some(*run)),
                        Answer::NotBegun => Ok(None),
                        Answer::Failed => Err(()),
                    };
                    handing_out &= answer.as_ref().is_ok_and(|r| !is_last(r));
                    answers[i] = Some(answer);
                }
                Event::Closed(w) => {
                    workers[w].alive = false;
                    if let Some(i) = workers[w].current.take() {
                        if self.signals.received().is_some() {
                            continue;
                        }
                        let status = workers[w].child.wait().map(|s| s.to_string()).unwrap_or_default();
                        return Err(worker_error(format!(
                            "--jobs: the worker process solving start {i} died ({status}); \
                             --jobs 1 solves every start in this process"
                        )));
                    }
                }
            }
        }
        // In start order, as `InProcess` runs them. A start whose solve failed on a worker is
        // solved again here, so that the error is the one `--jobs 1` reports; one not handed out
        // (after such a failure, or once the budget was spent) is run here as `InProcess` would.
        let mut runs = Vec::with_capacity(n);
        // After a signal the stop flag ends such a solve at its first iteration.
        for (i, answer) in answers.into_iter().enumerate() {
            let run = match answer {
                Some(Ok(run)) => run,
                Some(Err(())) | None => run_start(problem, obstacles, i, &starts.guesses[i], request)?,
            };
            let last = is_last(&run);
            runs.push(run);
            if last {
                break;
            }
        }
        Ok(runs)
    }
}

enum Answer<const D: usize> {
    Done(Box<StartRun<D>>),
    NotBegun,
    Failed,
}

fn parse_answer<const D: usize>(line: &str) -> Result<(usize, Answer<D>), AppError> {
    let bad = || worker_error(format!("--jobs: a worker wrote `{}`", line.chars().take(80).collect::<String>()));
    let mut words = line.splitn(3, ' ');
    let (verb, index) = (words.next().unwrap_or(""), words.next().unwrap_or(""));
    let index: usize = index.parse().map_err(|_| bad())?;
    let answer = match verb {
        "done" => {
            let run = start_wire::decode(words.next().ok_or_else(bad)?)
                .map_err(|e| worker_error(format!("--jobs: start {index}: {e}")))?;
            Answer::Done(Box::new(run))
        }
        "none" => Answer::NotBegun,
        "error" => Answer::Failed,
        _ => return Err(bad()),
    };
    Ok((index, answer))
}

/// A start worker (`--start-worker PID:HASH`): reads the config text, validates it with the
/// command line's `--set` and `--init` as the run did, checks it is the run's problem, then
/// solves each start it is sent.
pub(crate) fn serve(cli: &Cli, worker: &str) -> Result<ExitCode, AppError> {
    let usage = || AppError::Usage("--start-worker needs PID:HASH".into());
    let (parent, hash) = worker.split_once(':').ok_or_else(usage)?;
    let parent: u32 = parent.parse().map_err(|_| usage())?;
    if !plan::io::os::die_with_parent(parent).map_err(|e| worker_error(format!("start worker: prctl: {e}")))? {
        return Ok(ExitCode::from(crate::cli::verdict::EXIT_TERMINATED));
    }
    let signals = Signals::install()?;
    signals.farewell(""); // the run says what a signal did
    let mut input = BufReader::new(std::io::stdin().lock());
    let mut line = String::new();
    input.read_line(&mut line).map_err(|e| worker_error(format!("start worker: {e}")))?;
    let len: usize = line.trim().strip_prefix("config ").and_then(|l| l.parse().ok()).ok_or_else(usage)?;
    let mut text = vec![0; len];
    input.read_exact(&mut text).map_err(|e| worker_error(format!("start worker: {e}")))?;
    let text = String::from_utf8(text).map_err(|_| worker_error("start worker: the config is not UTF-8".into()))?;
    let source = Source::of_text(&cli.config, text);
    match source.load(&crate::cli::phases::overrides(cli)?)? {
        config::Validated::Plane(loaded) => serve_loaded(cli, hash, &signals, input, loaded),
        config::Validated::Space(loaded) => serve_loaded(cli, hash, &signals, input, loaded),
    }
}

/// The worker's loop for a validated problem of `D` dimensions: each `start I R` line solved and
/// answered, until `quit` or the end of input.
fn serve_loaded<const D: usize>(
    cli: &Cli,
    hash: &str,
    signals: &Signals,
    input: impl BufRead,
    loaded: config::Loaded<D>,
) -> Result<ExitCode, AppError>
where
    Dim<D>: Geometry<D>,
{
    if config::problem_hash(&loaded) != hash {
        return Err(worker_error(format!(
            "--jobs: {} or a file it names changed while the run was starting; run it again",
            config::display_name(&cli.config).display()
        )));
    }
    let mut problem = loaded.problem;
    crate::cli::phases::for_this_run(cli, &mut problem);
    let starts = plan::strategy::starts(&problem);
    let obstacles = Union::new(&problem.obstacles);
    let stdout = std::io::stdout();
    for line in input.lines() {
        let Ok(line) = line else { break };
        let mut words = line.split(' ');
        if words.next() != Some("start") {
            break;
        }
        let i: usize = words
            .next()
            .and_then(|w| w.parse().ok())
            .filter(|&i| i < starts.guesses.len())
            .ok_or_else(|| worker_error(format!("start worker: bad line `{line}`")))?;
        let deadline = match words.next() {
            Some("-") | None => None,
            Some(r) => Some(Instant::now() + Duration::from_secs_f64(r.parse::<f64>().unwrap_or(0.0).max(0.0))),
        };
        let request = SolveRequest { verbose: cli.verbose, stop: Some(signals.flag()), extra_options: &[], deadline };
        let answer = match run_start(&problem, &obstacles, i, &starts.guesses[i], &request) {
            Ok(Some(run)) => format!("done {i} {}\n", start_wire::encode(&run)),
            Ok(None) => format!("none {i}\n"),
            Err(_) => format!("error {i}\n"),
        };
        // One write per answer, so that a worker killed mid-line leaves no whole-looking line.
        let mut out = stdout.lock();
        if out.write_all(answer.as_bytes()).and_then(|()| out.flush()).is_err() {
            break;
        }
    }
    Ok(ExitCode::SUCCESS)
}
