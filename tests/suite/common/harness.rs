//! The one harness for driving the real `plan` binary: a sandbox directory, a run with one
//! environment policy, assertions on exit code and stderr, and one reader for CSV and JSON output.
//!
//! Every run starts from the same environment: variables that change plan's behaviour
//! (`PLAN_*` fault injection and pause points, backtraces, locale) are removed unless the test
//! passes them explicitly, so a developer's shell cannot make a test pass or fail.
#![allow(dead_code)] // each test crate uses its own subset

use std::ffi::OsStr;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Variables removed from every run's environment (see the module note).
pub const CLEARED_ENV: [&str; 11] = [
    "PLAN_FAULT",
    "PLAN_SWEEP_ABORT_AT",
    "PLAN_PAUSE",
    "PLAN_TRACE_SOLVES",
    "RUST_BACKTRACE",
    "RUST_LIB_BACKTRACE",
    "LC_ALL",
    "LC_NUMERIC",
    "LANG",
    "LOCPATH",
    "PLAN_TEST",
];

/// Longest a single run may take before the test fails (debug builds, loaded machine).
pub const RUN_TIMEOUT: Duration = Duration::from_secs(300);

/// The repository root (where Cargo.toml is).
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A file of the repository, e.g. `repo_file("configs/default.toml")`.
pub fn repo_file(relative: &str) -> PathBuf {
    repo().join(relative)
}

/// The path of the `plan` binary the tests run: the one cargo built for them, or the one
/// `PLAN_TEST_BINARY` names (`.ci/run` stage 3b runs the references against the dynamically
/// linked build that way, without compiling the tests a second time).
pub fn plan_binary() -> &'static Path {
    static BINARY: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BINARY.get_or_init(|| match std::env::var_os("PLAN_TEST_BINARY") {
        Some(path) if !path.is_empty() => {
            let path = PathBuf::from(path);
            assert!(path.is_file(), "PLAN_TEST_BINARY={} is not a file", path.display());
            path
        }
        _ => PathBuf::from(env!("CARGO_BIN_EXE_plan")),
    })
}

/// A temporary working directory for one test; removed on drop.
pub struct Sandbox {
    dir: tempfile::TempDir,
}

impl Default for Sandbox {
    fn default() -> Self {
        Self::new()
    }
}

impl Sandbox {
    pub fn new() -> Sandbox {
        Sandbox { dir: tempfile::tempdir().expect("create a temporary directory") }
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// The absolute path of `name` inside the sandbox, as a string for argument lists.
    pub fn file(&self, name: &str) -> String {
        self.path().join(name).to_str().expect("UTF-8 temporary path").to_string()
    }

    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> String {
        let path = self.path().join(name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).expect("create sandbox subdirectory");
        }
        fs::write(&path, contents).unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
        self.file(name)
    }

    pub fn read(&self, name: &str) -> Vec<u8> {
        let path = self.path().join(name);
        fs::read(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
    }

    pub fn read_string(&self, name: &str) -> String {
        String::from_utf8(self.read(name)).expect("UTF-8 output")
    }

    /// `name` parsed as JSON.
    pub fn json(&self, name: &str) -> serde_json::Value {
        json(&self.read(name))
    }

    /// `name` parsed as CSV.
    pub fn csv(&self, name: &str) -> Csv {
        Csv::parse(&self.read(name))
    }

    pub fn exists(&self, name: &str) -> bool {
        self.path().join(name).exists()
    }

    /// Names of every entry in the sandbox (hidden temporary files included), sorted.
    pub fn entries(&self) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(self.path())
            .expect("list sandbox")
            .map(|e| e.expect("sandbox entry").file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// Every entry below the sandbox (subdirectories walked, directories listed too) as a path
    /// relative to the sandbox, sorted.
    pub fn entries_below(&self) -> Vec<String> {
        fn walk(dir: &Path, root: &Path, out: &mut Vec<String>) {
            for entry in fs::read_dir(dir).unwrap_or_else(|e| panic!("list {}: {e}", dir.display())) {
                let path = entry.expect("sandbox entry").path();
                out.push(path.strip_prefix(root).expect("below the sandbox").display().to_string());
                if path.is_dir() {
                    walk(&path, root, out);
                }
            }
        }
        let mut out = Vec::new();
        walk(self.path(), self.path(), &mut out);
        out.sort();
        out
    }

    /// Every entry (hidden ones included) with its bytes (`None` for a directory), sorted by
    /// name: equal snapshots mean nothing was created, removed or changed.
    pub fn snapshot(&self) -> Vec<(String, Option<Vec<u8>>)> {
        self.entries()
            .into_iter()
            .map(|name| {
                let path = self.path().join(&name);
                let bytes = if path.is_dir() { None } else { Some(fs::read(&path).unwrap_or_default()) };
                (name, bytes)
            })
            .collect()
    }

    /// Every file below the sandbox (subdirectories walked) with its bytes, keyed by the path
    /// relative to the sandbox: equal trees mean no file anywhere was created, removed or changed.
    pub fn tree(&self) -> std::collections::BTreeMap<PathBuf, Vec<u8>> {
        self.tree_of(".")
    }

    /// Like [`Sandbox::tree`], for the files below one subdirectory (paths relative to it).
    pub fn tree_of(&self, subdir: &str) -> std::collections::BTreeMap<PathBuf, Vec<u8>> {
        fn walk(dir: &Path, root: &Path, out: &mut std::collections::BTreeMap<PathBuf, Vec<u8>>) {
            for entry in fs::read_dir(dir).unwrap_or_else(|e| panic!("list {}: {e}", dir.display())) {
                let path = entry.expect("sandbox entry").path();
                if path.is_dir() {
                    walk(&path, root, out);
                } else {
                    let contents = fs::read(&path).unwrap_or_default();
                    out.insert(path.strip_prefix(root).expect("below the sandbox").to_path_buf(), contents);
                }
            }
        }
        let mut files = std::collections::BTreeMap::new();
        let root = self.path().join(subdir);
        walk(&root, &root, &mut files);
        files
    }

    /// Runs `sh -c script` in the sandbox (`$PLAN` is the binary), for redirections and pipes.
    pub fn sh(&self, script: &str) -> Run {
        Invocation::shell(script).dir(self.path()).run()
    }

    /// Runs `plan ARGS` with the sandbox as working directory.
    pub fn plan<S: AsRef<OsStr>>(&self, args: &[S]) -> Run {
        Invocation::new(args).dir(self.path()).run()
    }

    /// Runs `plan ARGS` with extra environment variables.
    pub fn plan_env<S: AsRef<OsStr>>(&self, args: &[S], env: &[(&str, &str)]) -> Run {
        Invocation::new(args).dir(self.path()).envs(env).run()
    }

    /// Runs `plan ARGS` with `stdin` as standard input.
    pub fn plan_stdin<S: AsRef<OsStr>>(&self, args: &[S], stdin: &[u8]) -> Run {
        Invocation::new(args).dir(self.path()).stdin(stdin).run()
    }
}

/// One run of the binary being prepared; `run` executes it under the common environment policy.
pub struct Invocation {
    /// Runs before the binary (e.g. `setpriv --reuid=nobody`); empty: the binary itself.
    wrapper: Vec<std::ffi::OsString>,
    /// `Some(path)`: this copy of the binary instead of [`plan_binary`] (see [`OtherUser`]).
    binary: Option<PathBuf>,
    /// `Some(script)`: run `sh -c script` instead, with `$PLAN` naming the binary.
    shell: Option<String>,
    args: Vec<std::ffi::OsString>,
    dir: Option<PathBuf>,
    env: Vec<(String, String)>,
    stdin: Option<Vec<u8>>,
    timeout: Duration,
    /// `Some(kib)`: the run's address space is limited to `kib` KiB (`ulimit -v`).
    memory_limit_kib: Option<u64>,
}

impl Invocation {
    pub fn new<S: AsRef<OsStr>>(args: &[S]) -> Invocation {
        Invocation {
            wrapper: Vec::new(),
            binary: None,
            shell: None,
            args: args.iter().map(|a| a.as_ref().to_os_string()).collect(),
            dir: None,
            env: Vec::new(),
            stdin: None,
            timeout: RUN_TIMEOUT,
            memory_limit_kib: None,
        }
    }

    /// `sh -c script` under the same environment policy, `$PLAN` naming the binary: for
    /// redirections (`>>log`, `>&-`) and pipelines (`| head -3`) the test cannot set up itself.
    pub fn shell(script: &str) -> Invocation {
        let mut invocation = Invocation::new::<&str>(&[]);
        invocation.shell = Some(script.to_string());
        invocation
    }

    /// Runs the binary through `wrapper` (its first element is the program), e.g. [`NOBODY`].
    pub fn wrapped(mut self, wrapper: &[&str]) -> Invocation {
        self.wrapper = wrapper.iter().map(std::ffi::OsString::from).collect();
        self
    }

    /// Runs `binary` instead of [`plan_binary`] (a copy another user can reach: [`OtherUser`]).
    pub fn binary(mut self, binary: &Path) -> Invocation {
        self.binary = Some(binary.to_path_buf());
        self
    }

    pub fn dir(mut self, dir: &Path) -> Invocation {
        self.dir = Some(dir.to_path_buf());
        self
    }

    pub fn envs(mut self, env: &[(&str, &str)]) -> Invocation {
        self.env.extend(env.iter().map(|(k, v)| (k.to_string(), v.to_string())));
        self
    }

    pub fn stdin(mut self, bytes: &[u8]) -> Invocation {
        self.stdin = Some(bytes.to_vec());
        self
    }

    /// Fails the test (after killing the run) when it takes longer than `limit` (default
    /// [`RUN_TIMEOUT`]).
    pub fn timeout(mut self, limit: Duration) -> Invocation {
        self.timeout = limit;
        self
    }

    /// Runs under `ulimit -v kib` (through `bash`), so a run that tries to read an endless
    /// input into memory fails instead of taking the machine's memory.
    pub fn memory_limit_kib(mut self, kib: u64) -> Invocation {
        self.memory_limit_kib = Some(kib);
        self
    }

    /// The configured command, environment policy applied, not yet started.
    pub fn command(&self) -> std::process::Command {
        let binary = self.binary.as_deref().unwrap_or(plan_binary());
        let mut cmd = match (&self.shell, self.wrapper.split_first()) {
            (None, _) if self.memory_limit_kib.is_some() => {
                let kib = self.memory_limit_kib.unwrap_or_default();
                let mut cmd = std::process::Command::new("bash");
                cmd.arg("-c").arg(format!("ulimit -v {kib}; exec \"$@\"")).arg("bash");
                cmd.args(&self.wrapper).arg(binary);
                cmd
            }
            (Some(script), _) => {
                let mut cmd = std::process::Command::new("sh");
                cmd.arg("-c").arg(script).env("PLAN", binary);
                cmd
            }
            (None, Some((program, rest))) => {
                let mut cmd = std::process::Command::new(program);
                cmd.args(rest).arg(binary);
                cmd
            }
            (None, None) => std::process::Command::new(binary),
        };
        for var in CLEARED_ENV {
            cmd.env_remove(var);
        }
        cmd.args(&self.args);
        if let Some(dir) = &self.dir {
            cmd.current_dir(dir);
        }
        for (k, v) in &self.env {
            cmd.env(k, v);
        }
        cmd
    }

    /// Starts the run with piped standard streams (stdin empty) and returns at once, for tests
    /// that act while it runs (signals).
    pub fn spawn(&self) -> std::process::Child {
        use std::process::Stdio;
        let mut cmd = self.command();
        cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
        cmd.spawn().expect("start plan")
    }

    /// The arguments as shown in a failure report.
    fn shown_args(&self) -> Vec<String> {
        match &self.shell {
            Some(script) => vec![format!("(sh -c) {script}")],
            None => self.args.iter().map(|a| a.to_string_lossy().into_owned()).collect(),
        }
    }

    pub fn run(self) -> Run {
        use std::os::unix::process::ExitStatusExt;
        let started = Instant::now();
        let mut cmd = assert_cmd::Command::from_std(self.command());
        cmd.timeout(self.timeout);
        cmd.write_stdin(self.stdin.clone().unwrap_or_default());
        let output = cmd.output().expect("run plan");
        let elapsed = started.elapsed();
        // assert_cmd kills a run that outlives its timeout: that is a hang, never a result.
        assert!(
            output.status.code().is_some() || elapsed < self.timeout,
            "plan {} did not finish within {:?}",
            self.shown_args().join(" "),
            self.timeout
        );
        Run {
            args: self.shown_args(),
            code: output.status.code(),
            signal: output.status.signal(),
            stdout: output.stdout,
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
            elapsed,
        }
    }

    /// Waits for a run started with [`Invocation::spawn`] at `started` (reading both streams
    /// while it runs), killing it and failing the test if it outlives this invocation's timeout.
    pub fn wait(&self, mut child: std::process::Child, started: Instant) -> Run {
        use std::io::Read;
        use std::os::unix::process::ExitStatusExt;
        let reader = |stream: Option<Box<dyn Read + Send>>| {
            std::thread::spawn(move || {
                let mut bytes = Vec::new();
                if let Some(mut stream) = stream {
                    let _ = stream.read_to_end(&mut bytes);
                }
                bytes
            })
        };
        let out = reader(child.stdout.take().map(|s| Box::new(s) as Box<dyn Read + Send>));
        let err = reader(child.stderr.take().map(|s| Box::new(s) as Box<dyn Read + Send>));
        let status = loop {
            if let Some(status) = child.try_wait().expect("try_wait") {
                break status;
            }
            if started.elapsed() > self.timeout {
                let _ = child.kill();
                let _ = child.wait();
                panic!("plan {} did not finish within {:?}", self.shown_args().join(" "), self.timeout);
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let elapsed = started.elapsed();
        Run {
            args: self.shown_args(),
            code: status.code(),
            signal: status.signal(),
            stdout: out.join().expect("stdout reader"),
            stderr: String::from_utf8_lossy(&err.join().expect("stderr reader")).into_owned(),
            elapsed,
        }
    }
}

/// Runs a program as the unprivileged user `nobody` (the binary must be reachable by it: use
/// [`OtherUser`], never this with [`plan_binary`] directly).
pub const NOBODY: [&str; 4] = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"];

/// Whether every directory from the root down to `dir` lets other users through (`o+x`), so
/// `nobody` can reach what is inside it.
pub fn reachable_by_others(dir: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    let Ok(dir) = dir.canonicalize() else { return false };
    dir.ancestors().all(|d| fs::metadata(d).is_ok_and(|m| m.permissions().mode() & 0o001 != 0))
}

/// Everything a test needs to run plan as `nobody` (via [`NOBODY`]) wherever the checkout is:
/// a fresh directory (mode 0755, in a temporary directory whose every parent lets others
/// through) holding a copy of the binary, into which the test copies what the run must read
/// ([`OtherUser::share`]) — the checkout itself may sit in a 0700 directory (root's home, a
/// `mktemp -d`), which `nobody` cannot enter. (setpriv happens to reach a binary there, as it
/// execs with root's access still in force, but nothing the run opens afterwards would be: the
/// copy keeps every path the run needs out of the checkout.) Removed on drop.
pub struct OtherUser {
    dir: tempfile::TempDir,
    binary: PathBuf,
}

impl OtherUser {
    /// The means to run plan as `nobody`, or why that cannot be done here (for the test's
    /// `skipped: TEST (reason)` line).
    pub fn new() -> Result<OtherUser, String> {
        use std::os::unix::fs::PermissionsExt;
        let base = Self::base()?;
        let dir = tempfile::Builder::new()
            .prefix("plan-as-nobody.")
            .tempdir_in(&base)
            .map_err(|e| format!("cannot create a directory in {}: {e}", base.display()))?;
        fs::set_permissions(dir.path(), fs::Permissions::from_mode(0o755)).expect("chmod 0755 the shared directory");
        let binary = dir.path().join("plan");
        fs::copy(plan_binary(), &binary).map_err(|e| format!("cannot copy the binary into {}: {e}", base.display()))?;
        fs::set_permissions(&binary, fs::Permissions::from_mode(0o755)).expect("chmod 0755 the binary's copy");
        // The tests share one process: a thread that forks a child while fs::copy still holds the
        // copy open for writing lends the child that descriptor until the child execs, and an exec
        // of the copy meanwhile fails with ETXTBSY ("Text file busy"). Wait for those children.
        let mut tries = 0;
        let probe = loop {
            let probe = std::process::Command::new(NOBODY[0])
                .args(&NOBODY[1..])
                .arg(&binary)
                .arg("--version")
                .output()
                .map_err(|e| format!("cannot run {}: {e}", NOBODY[0]))?;
            tries += 1;
            if probe.status.success()
                || tries == 100
                || !String::from_utf8_lossy(&probe.stderr).contains("Text file busy")
            {
                break probe;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        if !probe.status.success() {
            return Err(format!(
                "`{} {} --version` failed ({}): {}",
                NOBODY.join(" "),
                binary.display(),
                probe.status,
                String::from_utf8_lossy(&probe.stderr).trim()
            ));
        }
        Ok(OtherUser { dir, binary })
    }

    /// Where the shared directory and [`OtherUser::sandbox`]es go: the temporary directory
    /// when `nobody` can reach it, else /tmp.
    fn base() -> Result<PathBuf, String> {
        let temp = std::env::temp_dir();
        [temp.clone(), PathBuf::from("/tmp")].into_iter().find(|d| reachable_by_others(d)).ok_or_else(|| {
            format!("neither {} nor /tmp can be reached by other users (a parent lacks o+x)", temp.display())
        })
    }

    /// The copy of the binary `nobody` runs.
    pub fn binary(&self) -> &Path {
        &self.binary
    }

    /// Copies `from` (e.g. a config of the checkout) into the shared directory as `name`,
    /// readable by everyone, and returns its absolute path for argument lists.
    pub fn share(&self, from: &Path, name: &str) -> String {
        use std::os::unix::fs::PermissionsExt;
        let to = self.dir.path().join(name);
        fs::copy(from, &to).unwrap_or_else(|e| panic!("copy {} to {}: {e}", from.display(), to.display()));
        fs::set_permissions(&to, fs::Permissions::from_mode(0o644)).expect("chmod 0644 a shared file");
        to.to_str().expect("UTF-8 temporary path").to_string()
    }

    /// A temporary directory `nobody` can reach (next to the shared directory), with `mode`
    /// (e.g. 0o777 so it may write there, 0o1777 for a sticky directory).
    pub fn tempdir(&self, mode: u32) -> tempfile::TempDir {
        use std::os::unix::fs::PermissionsExt;
        let base = self.dir.path().parent().expect("the shared directory has a parent");
        let dir = tempfile::tempdir_in(base).expect("create a temporary directory");
        fs::set_permissions(dir.path(), fs::Permissions::from_mode(mode)).expect("chmod the temporary directory");
        dir
    }

    /// [`OtherUser::tempdir`] as a [`Sandbox`].
    pub fn sandbox(&self, mode: u32) -> Sandbox {
        Sandbox { dir: self.tempdir(mode) }
    }

    /// `plan ARGS` as `nobody`, through the binary's copy.
    pub fn invocation<S: AsRef<OsStr>>(&self, args: &[S]) -> Invocation {
        Invocation::new(args).wrapped(&NOBODY).binary(&self.binary)
    }
}

/// The iteration counts Ipopt printed itself (`Number of Iterations....: N`, one per solve, in
/// the order the solves ran) in a `--verbose` run's stderr: a count that does not come through
/// plan's own iteration callback.
pub fn ipopt_logged_iterations(stderr: &str) -> Vec<u64> {
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix("Number of Iterations....:"))
        .map(|n| n.trim().parse().unwrap_or_else(|e| panic!("Ipopt's iteration count `{n}`: {e}")))
        .collect()
}

/// Sends `signal` (a number, e.g. 2 for SIGINT) to a running child, with kill(1): the tests
/// need no `unsafe` of their own.
pub fn send_signal(child: &std::process::Child, signal: i32) {
    let pid = child.id();
    let status = std::process::Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .status()
        .expect("run kill(1)");
    assert!(status.success(), "kill -{signal} {pid} failed: {status}");
}

/// Whether the tests run as root (effective uid 0).
pub fn running_as_root() -> bool {
    plan::io::os::effective_uid() == 0
}

/// What a run left: exit code, both streams and how long it took.
pub struct Run {
    pub args: Vec<String>,
    /// `None` when a signal ended the process.
    pub code: Option<i32>,
    /// The signal that ended the process, if one did.
    pub signal: Option<i32>,
    pub stdout: Vec<u8>,
    pub stderr: String,
    pub elapsed: Duration,
}

impl Run {
    pub fn expect_code(&self, code: i32) -> &Run {
        assert_eq!(self.code, Some(code), "unexpected exit code\n{self:?}");
        self
    }

    pub fn expect_stderr_contains(&self, text: &str) -> &Run {
        assert!(self.stderr.contains(text), "stderr does not contain `{text}`\n{self:?}");
        self
    }

    pub fn expect_stderr_lacks(&self, text: &str) -> &Run {
        assert!(!self.stderr.contains(text), "stderr contains `{text}`\n{self:?}");
        self
    }

    /// No Rust panic report or backtrace on stderr (`panicked at`, not `panicked`: plan's own
    /// message for a caught callback panic says "the gradient callback panicked").
    pub fn expect_no_panic(&self) -> &Run {
        for marker in ["panicked at", "RUST_BACKTRACE", "stack backtrace"] {
            assert!(!self.stderr.contains(marker), "stderr shows a panic (`{marker}`)\n{self:?}");
        }
        self
    }

    /// The non-blank lines of stderr.
    pub fn stderr_lines(&self) -> Vec<&str> {
        self.stderr.lines().filter(|l| !l.trim().is_empty()).collect()
    }

    pub fn stdout_string(&self) -> String {
        String::from_utf8(self.stdout.clone()).expect("UTF-8 stdout")
    }
}

impl std::fmt::Debug for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let stdout = String::from_utf8_lossy(&self.stdout);
        let stdout: String = stdout.chars().take(2000).collect();
        write!(
            f,
            "  command: plan {}\n  exit code: {:?}, signal: {:?}, {:.3} s\n  stderr:\n{}\n  stdout (first 2000 chars):\n{}",
            self.args.join(" "),
            self.code,
            self.signal,
            self.elapsed.as_secs_f64(),
            self.stderr,
            stdout
        )
    }
}

/// A CSV read by header name: the columns and the rows as text (empty fields kept).
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// The header of every trajectory CSV plan writes.
pub const TRAJECTORY_HEADER: &str = "k,t,px,py,vx,vy,ax,ay";

impl Csv {
    /// Parses a trajectory CSV, checking its header is [`TRAJECTORY_HEADER`].
    pub fn trajectory_csv(bytes: &[u8]) -> Csv {
        let csv = Csv::parse(bytes);
        assert_eq!(csv.header.join(","), TRAJECTORY_HEADER, "trajectory CSV header");
        csv
    }

    /// Parses strictly: every record has as many fields as the header.
    pub fn parse(bytes: &[u8]) -> Csv {
        let mut reader = csv::ReaderBuilder::new().has_headers(true).flexible(false).from_reader(bytes);
        let header = reader.headers().expect("CSV header").iter().map(String::from).collect();
        let rows = reader
            .records()
            .map(|r| r.unwrap_or_else(|e| panic!("bad CSV record: {e}")).iter().map(String::from).collect())
            .collect();
        Csv { header, rows }
    }

    /// Index of a column by name.
    pub fn column(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column `{name}` in {:?}", self.header))
    }

    /// One column as numbers; empty fields are `None`.
    pub fn numbers(&self, name: &str) -> Vec<Option<f64>> {
        let c = self.column(name);
        self.rows
            .iter()
            .map(|r| (!r[c].is_empty()).then(|| r[c].parse().unwrap_or_else(|_| panic!("`{}` is not a number", r[c]))))
            .collect()
    }

    /// Row k as numbers (empty fields are NaN), in header order.
    pub fn row(&self, k: usize) -> Vec<f64> {
        self.rows[k].iter().map(|f| if f.is_empty() { f64::NAN } else { f.parse().expect("number") }).collect()
    }
}

impl Csv {
    /// The states x_0..x_N and controls u_0..u_{N−1} of a plan trajectory CSV (by column
    /// name; the last row must have no control).
    pub fn trajectory(&self) -> (Vec<[f64; 4]>, Vec<[f64; 2]>) {
        let col = |name: &str| self.numbers(name);
        let (px, py, vx, vy, ax, ay) = (col("px"), col("py"), col("vx"), col("vy"), col("ax"), col("ay"));
        let number = |v: Option<f64>, k: usize| v.unwrap_or_else(|| panic!("row {k} has an empty state field"));
        let states: Vec<[f64; 4]> = (0..self.rows.len())
            .map(|k| [number(px[k], k), number(py[k], k), number(vx[k], k), number(vy[k], k)])
            .collect();
        let n = states.len().checked_sub(1).expect("a trajectory has at least one row");
        assert!(ax[n].is_none() && ay[n].is_none(), "the last row has no control");
        let controls = (0..n).map(|k| [number(ax[k], k), number(ay[k], k)]).collect();
        (states, controls)
    }

    /// Field (`row`, `column`) as a finite number, `None` when empty (plan never writes a
    /// non-finite number, so one fails the test).
    pub fn field(&self, row: usize, column: usize) -> Option<f64> {
        let text = &self.rows[row][column];
        (!text.is_empty()).then(|| {
            let v: f64 = text.parse().unwrap_or_else(|_| panic!("data row {row}: `{text}` is not a number"));
            assert!(v.is_finite(), "data row {row} column {column}: {v}");
            v
        })
    }

    /// Field (`row`, `column`) as a finite number; an empty field fails the test.
    pub fn get(&self, row: usize, column: usize) -> f64 {
        self.field(row, column).unwrap_or_else(|| panic!("row {row} column {column} is empty"))
    }

    /// Every row as finite numbers in header order, empty fields `None`.
    pub fn optional_rows(&self) -> Vec<Vec<Option<f64>>> {
        (0..self.rows.len()).map(|r| (0..self.rows[r].len()).map(|c| self.field(r, c)).collect()).collect()
    }

    /// The largest |difference| over every field but `k` (column 0) of two trajectory CSVs with
    /// the same rows; an empty field must meet an empty one (otherwise infinity).
    pub fn max_difference(&self, other: &Csv) -> f64 {
        assert_eq!(self.rows.len(), other.rows.len(), "row counts differ");
        let (mine, theirs) = (self.optional_rows(), other.optional_rows());
        let mut worst = 0.0f64;
        for (a, b) in mine.iter().zip(&theirs) {
            for c in 1..8 {
                match (a[c], b[c]) {
                    (Some(x), Some(y)) => worst = worst.max((x - y).abs()),
                    (None, None) => {}
                    _ => return f64::INFINITY,
                }
            }
        }
        worst
    }

    /// The knot rows as a `plan::model::trajectory::Trajectory` (k and t checked against `dt`).
    pub fn plan_trajectory(&self, dt: f64) -> plan::model::trajectory::Trajectory {
        let rows = self.optional_rows();
        trajectory_from_rows(&rows.iter().map(|r| r.as_slice()).collect::<Vec<_>>(), dt)
    }
}

/// Rows `[k, t, px, py, vx, vy, ax, ay]` (ax, ay empty on the last) → a `Trajectory`.
pub fn trajectory_from_rows(rows: &[&[Option<f64>]], dt: f64) -> plan::model::trajectory::Trajectory {
    use plan::model::trajectory::{Trajectory, control_index, state_index, variable_count};
    let steps = rows.len() - 1;
    let mut z = vec![0.0; variable_count::<2>(2, steps)];
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0], Some(k as f64), "k column of row {k}");
        let t = row[1].unwrap_or_else(|| panic!("row {k} has no t"));
        assert!((t - k as f64 * dt).abs() < 1e-9, "t column of row {k}: {t}");
        for c in 0..4 {
            z[state_index::<2>(2, k) + c] = row[2 + c].unwrap_or_else(|| panic!("row {k} column {} is empty", 2 + c));
        }
        if k < steps {
            for c in 0..2 {
                z[control_index::<2>(2, k) + c] =
                    row[6 + c].unwrap_or_else(|| panic!("row {k} column {} is empty", 6 + c));
            }
        } else {
            assert_eq!((row[6], row[7]), (None, None), "the last row has no control");
        }
    }
    Trajectory { steps, dt, z, intervals: Vec::new() }
}

/// Parses a JSON document, showing it when it is not JSON.
pub fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", String::from_utf8_lossy(bytes)))
}
