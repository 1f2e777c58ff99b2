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
pub const CLEARED_ENV: [&str; 10] = [
    "PLAN_FAULT",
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

/// The path of the `plan` binary cargo built for these tests.
pub fn plan_binary() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_plan"))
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
    /// `Some(script)`: run `sh -c script` instead, with `$PLAN` naming the binary.
    shell: Option<String>,
    args: Vec<std::ffi::OsString>,
    dir: Option<PathBuf>,
    env: Vec<(String, String)>,
    stdin: Option<Vec<u8>>,
}

impl Invocation {
    pub fn new<S: AsRef<OsStr>>(args: &[S]) -> Invocation {
        Invocation {
            wrapper: Vec::new(),
            shell: None,
            args: args.iter().map(|a| a.as_ref().to_os_string()).collect(),
            dir: None,
            env: Vec::new(),
            stdin: None,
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

    /// The configured command, environment policy applied, not yet started.
    pub fn command(&self) -> std::process::Command {
        let mut cmd = match (&self.shell, self.wrapper.split_first()) {
            (Some(script), _) => {
                let mut cmd = std::process::Command::new("sh");
                cmd.arg("-c").arg(script).env("PLAN", plan_binary());
                cmd
            }
            (None, Some((program, rest))) => {
                let mut cmd = std::process::Command::new(program);
                cmd.args(rest).arg(plan_binary());
                cmd
            }
            (None, None) => std::process::Command::new(plan_binary()),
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

    pub fn run(self) -> Run {
        let started = Instant::now();
        let mut cmd = assert_cmd::Command::from_std(self.command());
        cmd.timeout(RUN_TIMEOUT);
        cmd.write_stdin(self.stdin.clone().unwrap_or_default());
        let output = cmd.output().expect("run plan");
        Run {
            args: match &self.shell {
                Some(script) => vec![format!("(sh -c) {script}")],
                None => self.args.iter().map(|a| a.to_string_lossy().into_owned()).collect(),
            },
            code: output.status.code(),
            stdout: output.stdout,
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
            elapsed: started.elapsed(),
        }
    }
}

/// Runs a program as the unprivileged user `nobody` (the binary must be reachable by it).
pub const NOBODY: [&str; 4] = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"];

/// Whether [`NOBODY`] works here (setpriv installed and allowed to change user, i.e. we are root).
pub fn can_run_as_nobody() -> bool {
    std::process::Command::new(NOBODY[0])
        .args(&NOBODY[1..])
        .arg(plan_binary())
        .arg("--version")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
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

    pub fn expect_no_panic(&self) -> &Run {
        for marker in ["panicked", "RUST_BACKTRACE"] {
            assert!(!self.stderr.contains(marker), "stderr shows a panic (`{marker}`)\n{self:?}");
        }
        self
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
            "  command: plan {}\n  exit code: {:?}\n  stderr:\n{}\n  stdout (first 2000 chars):\n{}",
            self.args.join(" "),
            self.code,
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

impl Csv {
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

/// Parses a JSON document, showing it when it is not JSON.
pub fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", String::from_utf8_lossy(bytes)))
}
