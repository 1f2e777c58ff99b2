//! Outputs never destroy inputs or streams: same-file clashes, read-only targets, closed and
//! broken standard output, `/dev/stdout`-style streams, non-UTF-8 paths, the umask, signals in
//! the publish window and fsync, each through the real binary.

use crate::common::harness::*;
use crate::common::scenarios::seed_config;

use std::ffi::OsStr;
use std::fs;
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::time::{Duration, Instant};

fn seed_reference() -> Vec<u8> {
    fs::read(repo_file("tests/reference/seed_default.csv")).unwrap()
}

/// The seed trajectory CSV as plan writes it to standard output.
fn seed_csv(sandbox: &Sandbox) -> Vec<u8> {
    let run = sandbox.plan(&["--config", &seed_config(), "-q"]);
    run.expect_code(0);
    run.stdout.clone()
}

/// A refusal before any work: exit 2, every `expect` in the one-line message, nothing solved,
/// nothing in the sandbox created, removed or changed.
fn expect_refused_before_work(sandbox: &Sandbox, run: &Run, before: &[(String, Option<Vec<u8>>)], expect: &[&str]) {
    run.expect_code(2).expect_no_panic().expect_stderr_lacks("optimal");
    for text in expect {
        run.expect_stderr_contains(text);
    }
    assert_eq!(run.stderr.lines().filter(|l| !l.trim().is_empty()).count(), 1, "one error line\n{run:?}");
    assert_eq!(sandbox.snapshot(), before, "files changed\n{run:?}");
}

#[test]
fn an_output_naming_an_input_or_another_output_is_refused_before_any_work() {
    let sandbox = Sandbox::new();
    sandbox.write("c.toml", fs::read(seed_config()).unwrap());
    sandbox.write("ref.csv", seed_reference());
    sandbox.write("init.csv", seed_reference());
    sandbox.write("guess.csv", seed_reference());
    let config = fs::read_to_string(seed_config()).unwrap();
    sandbox.write("from.toml", config.replace("[initial_guess]\n", "[initial_guess]\nfrom_csv = \"guess.csv\"\n"));
    sandbox.write("real.csv", "old\n");
    std::os::unix::fs::symlink("real.csv", sandbox.path().join("link.json")).unwrap();
    fs::hard_link(sandbox.path().join("c.toml"), sandbox.path().join("hard.csv")).unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (&["--config", "c.toml", "--out", "c.toml"], &["--out", "--config", "c.toml"]),
        (&["--config", "c.toml", "--compare", "ref.csv", "--out", "ref.csv"], &["--out", "--compare", "ref.csv"]),
        (
            &["--config", "c.toml", "--out", "o.csv", "--summary", "init.csv", "--init", "init.csv"],
            &["--summary", "--init", "init.csv"],
        ),
        (&["--config", "c.toml", "--out", "o.csv", "--plot", "c.toml"], &["--plot", "--config", "c.toml"]),
        (&["--config", "c.toml", "--out", "real.csv", "--summary", "link.json"], &["--out", "--summary", "link.json"]),
        (&["--config", "from.toml", "--out", "guess.csv"], &["--out", "initial_guess.from_csv", "guess.csv"]),
        (&["--config", "c.toml", "--out", "hard.csv"], &["--out", "--config", "hard.csv"]),
        (
            &["--config", "c.toml", "--out", "o.csv", "--compare", "ref.csv", "--compare-report", "ref.csv"],
            &["--compare-report", "--compare", "ref.csv"],
        ),
        (&["--config", "./c.toml", "--out", "o.csv", "--summary", "sub/../c.toml"], &["--summary", "--config"]),
    ];
    fs::create_dir(sandbox.path().join("sub")).unwrap();
    for (args, expect) in cases {
        let before = sandbox.snapshot();
        let run = sandbox.plan(args);
        expect_refused_before_work(&sandbox, &run, &before, expect);
    }
    // `--config -` is the file standard input comes from.
    let before = sandbox.snapshot();
    let run = sandbox.sh("\"$PLAN\" --config - --out c.toml < c.toml");
    expect_refused_before_work(&sandbox, &run, &before, &["--out c.toml", "--config -"]);
}

/// As root, the unprivileged case runs as `nobody`, reading a copy of the config it can reach
/// ([`OtherUser`]: the checkout may be in a 0700 directory).
#[test]
fn a_read_only_target_is_refused_before_solving_unless_the_user_may_write_it() {
    let root = running_as_root();
    let read_only_target = |sandbox: &Sandbox| {
        let ro = sandbox.write("ro.csv", "old\n");
        fs::set_permissions(&ro, fs::Permissions::from_mode(0o444)).unwrap();
        ro
    };
    if root {
        match OtherUser::new() {
            Ok(other) => {
                let sandbox = other.sandbox(0o777);
                read_only_target(&sandbox);
                let config = other.share(std::path::Path::new(&seed_config()), "seed.toml");
                let args = ["--config", &config, "--out", "ro.csv", "--summary", "new.json"];
                let before = sandbox.snapshot();
                let run = other.invocation(&args).dir(sandbox.path()).run();
                expect_refused_before_work(&sandbox, &run, &before, &["ro.csv", "read-only"]);
                run.expect_stderr_lacks(&config);
            }
            Err(reason) => eprintln!("skipped: a_read_only_target_is_refused_before_solving, as nobody ({reason})"),
        }
    }
    let sandbox = Sandbox::new();
    let ro = read_only_target(&sandbox);
    let args = ["--config", &seed_config(), "--out", "ro.csv", "--summary", "new.json"];
    if root {
        // Root may write a mode-444 file (as `cp` does), so replacing it is allowed; its mode stays.
        sandbox.plan(&args).expect_code(0);
        assert_eq!(sandbox.read("ro.csv"), seed_csv(&sandbox));
        assert_eq!(fs::metadata(&ro).unwrap().permissions().mode() & 0o7777, 0o444);
    } else {
        let before = sandbox.snapshot();
        let run = sandbox.plan(&args);
        expect_refused_before_work(&sandbox, &run, &before, &["ro.csv", "read-only"]);
    }
}

#[test]
fn a_closed_standard_output_is_an_error_not_a_silent_success() {
    let sandbox = Sandbox::new();
    for outputs in ["--out -", "--out /dev/stdout", "--out o.csv --summary -", "--print-config"] {
        let before = sandbox.snapshot();
        let run = sandbox.sh(&format!("\"$PLAN\" --config '{}' {outputs} >&-", seed_config()));
        expect_refused_before_work(&sandbox, &run, &before, &["standard output", "closed"]);
    }
}

#[test]
fn a_broken_pipe_ends_quietly_like_unix_tools() {
    let sandbox = Sandbox::new();
    // ~3 MB of CSV: far more than a pipe holds, so `head` is gone before plan finishes writing.
    let run = sandbox.sh(&format!(
        "{{ \"$PLAN\" --config '{}' -q --sample-dt 0.0001 --out - --summary s.json 2>err.txt; echo $? >code.txt; }} | head -3 >head.txt",
        seed_config()
    ));
    run.expect_code(0);
    assert_eq!(sandbox.read_string("code.txt").trim(), "141", "killed by SIGPIPE as `cat` would be");
    assert_eq!(sandbox.read_string("err.txt"), "", "a broken pipe is not an error to report");
    assert_eq!(sandbox.read_string("head.txt").lines().count(), 3);
    assert_eq!(
        sandbox.entries(),
        ["code.txt", "err.txt", "head.txt"],
        "the summary is not written, no temporary files"
    );
}

#[test]
fn dev_stdout_dev_stderr_and_dev_fd_are_written_through_the_open_descriptor() {
    let sandbox = Sandbox::new();
    let csv = seed_csv(&sandbox);
    let config = seed_config();
    for spelling in ["/dev/stdout", "/dev/fd/1", "/proc/self/fd/1", "log"] {
        sandbox.write("log", "old\n");
        let inode = fs::metadata(sandbox.path().join("log")).unwrap().ino();
        let run = sandbox
            .sh(&format!("{{ echo start; \"$PLAN\" --config '{config}' -q --out {spelling}; echo end; }} >> log"));
        run.expect_code(0);
        let expected = format!("old\nstart\n{}end\n", String::from_utf8_lossy(&csv));
        assert_eq!(sandbox.read_string("log"), expected, "--out {spelling}: log must be appended to\n{run:?}");
        assert_eq!(fs::metadata(sandbox.path().join("log")).unwrap().ino(), inode, "--out {spelling} replaced log");
    }
    for (spelling, redirect) in [("/dev/stderr", "2>>ci.log"), ("/dev/fd/3", "3>>ci.log")] {
        sandbox.write("ci.log", "old\n");
        let inode = fs::metadata(sandbox.path().join("ci.log")).unwrap().ino();
        let run = sandbox.sh(&format!("\"$PLAN\" --config '{config}' -q --out o.csv --summary {spelling} {redirect}"));
        run.expect_code(0);
        let log = sandbox.read("ci.log");
        assert!(log.starts_with(b"old\n"), "--summary {spelling}: ci.log lost its content\n{run:?}");
        assert_eq!(json(&log[4..])["status"], "optimal");
        assert_eq!(
            fs::metadata(sandbox.path().join("ci.log")).unwrap().ino(),
            inode,
            "--summary {spelling} replaced ci.log"
        );
    }
    let before = sandbox.snapshot();
    let run = sandbox.plan(&["--config", &config, "--out", "/dev/stdout", "--summary", "-"]);
    expect_refused_before_work(
        &sandbox,
        &run,
        &before,
        &["--out /dev/stdout", "--summary -", "would all write to standard output"],
    );
    // --out already names a file: the advice is not to give one.
    run.expect_stderr_contains("give each of them its own file").expect_stderr_lacks("give --out FILE");
    // No --out: the trajectory goes to standard output too, and giving --out is the fix.
    let run = sandbox.plan(&["--config", &config, "--summary", "-"]);
    run.expect_code(2).expect_stderr_contains("(no --out means --out -); give --out FILE");
}

#[test]
fn non_utf8_paths_are_accepted_and_the_summary_still_written() {
    let sandbox = Sandbox::new();
    let name = |bytes: &[u8]| OsStr::from_bytes(bytes).to_os_string();
    let config = name(b"bad\xff.toml");
    fs::write(sandbox.path().join(&config), fs::read(seed_config()).unwrap()).unwrap();
    let reference = name(b"ref\xfe.csv");
    fs::write(sandbox.path().join(&reference), seed_reference()).unwrap();
    let (out, summary, plot) = (name(b"out\xfd.csv"), name(b"s\xfc.json"), name(b"p\xfb.svg"));
    let args = [
        OsStr::new("--config"),
        &config,
        OsStr::new("--compare"),
        &reference,
        OsStr::new("--out"),
        &out,
        OsStr::new("--summary"),
        &summary,
        OsStr::new("--plot"),
        &plot,
    ];
    let run = sandbox.plan(&args);
    run.expect_code(0);
    assert_eq!(fs::read(sandbox.path().join(&out)).unwrap(), seed_csv(&sandbox));
    let written = json(&fs::read(sandbox.path().join(&summary)).unwrap());
    assert_eq!(written["config"], "bad\u{fffd}.toml", "the JSON shows the undecodable byte as U+FFFD");
    assert_eq!(written["compare"]["passed"], true);
    assert!(sandbox.path().join(&plot).exists());
    // --init becomes initial_guess.from_csv, a TOML string: refused up front, naming --init.
    let init = name(b"init\xfa.csv");
    fs::write(sandbox.path().join(&init), seed_reference()).unwrap();
    let before = sandbox.snapshot();
    let run = sandbox.plan(&[
        OsStr::new("--config"),
        &config,
        OsStr::new("--out"),
        OsStr::new("o.csv"),
        OsStr::new("--init"),
        &init,
    ]);
    expect_refused_before_work(&sandbox, &run, &before, &["--init", "UTF-8"]);
}

#[test]
fn new_files_follow_the_umask_and_replaced_files_keep_their_mode() {
    let sandbox = Sandbox::new();
    let kept = sandbox.write("kept.csv", "old\n");
    fs::set_permissions(&kept, fs::Permissions::from_mode(0o640)).unwrap();
    let config = seed_config();
    for (umask, mode) in [("077", 0o600), ("002", 0o664), ("022", 0o644)] {
        let run = sandbox.sh(&format!(
            "umask {umask}; \"$PLAN\" --config '{config}' -q --out n{umask}.csv --summary n{umask}.json --plot n{umask}.svg"
        ));
        run.expect_code(0);
        for ext in ["csv", "json", "svg"] {
            let got =
                fs::metadata(sandbox.path().join(format!("n{umask}.{ext}"))).unwrap().permissions().mode() & 0o7777;
            assert_eq!(got, mode, "umask {umask}: n{umask}.{ext} has mode {got:o}, touch would give {mode:o}");
        }
    }
    sandbox.sh(&format!("umask 077; \"$PLAN\" --config '{config}' -q --out kept.csv")).expect_code(0);
    assert_eq!(fs::metadata(&kept).unwrap().permissions().mode() & 0o7777, 0o640, "a replaced file keeps its mode");
}

/// Waits for the run to reach `PLAN_PAUSE=before-publish`, sends `signal`, and returns the exit code.
fn signal_in_publish_window(sandbox: &Sandbox, signal: i32) -> (Option<i32>, String) {
    use std::io::{BufRead, BufReader};
    let args = ["--config", &seed_config(), "--out", "out.csv", "--summary", "s.json", "--plot", "p.svg"];
    let mut child = Invocation::new(&args).dir(sandbox.path()).envs(&[("PLAN_PAUSE", "before-publish")]).spawn();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines() {
            let line = line.unwrap_or_default();
            if line.contains("paused at PLAN_PAUSE=before-publish") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let deadline = Instant::now() + RUN_TIMEOUT;
    let paused = loop {
        if rx.recv_timeout(Duration::from_millis(50)).is_ok() {
            break true;
        }
        if child.try_wait().unwrap().is_some() || Instant::now() > deadline {
            break false;
        }
    };
    if paused {
        send_signal(&child, signal);
    } else {
        let _ = child.kill();
    }
    let status = child.wait().unwrap();
    let stderr = reader.join().unwrap();
    assert!(paused, "the run never reached the pause point before publishing\n{stderr}");
    (status.code(), stderr)
}

#[test]
fn a_signal_between_the_solve_and_publishing_writes_nothing() {
    for (signal, code, name) in [(libc::SIGINT, 130, "SIGINT"), (libc::SIGTERM, 143, "SIGTERM")] {
        let sandbox = Sandbox::new();
        sandbox.write("out.csv", "old\n");
        sandbox.write("s.json", "old\n");
        let before = sandbox.snapshot();
        let (got, stderr) = signal_in_publish_window(&sandbox, signal);
        assert_eq!(got, Some(code), "{name} in the publish window\n{stderr}");
        assert!(stderr.contains(&format!("interrupted by {name}; nothing was written")), "{stderr}");
        assert_eq!(sandbox.snapshot(), before, "{name}: files written or temporary files left\n{stderr}");
    }
}

#[test]
fn files_are_synced_before_the_rename_and_their_directory_after_it() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let run = sandbox.sh(&format!(
        "strace -f -qq -y -e trace=fsync,fdatasync,rename,renameat,renameat2 -o trace.txt \"$PLAN\" --config '{config}' -q --out o.csv"
    ));
    if run.code != Some(0) || !sandbox.exists("trace.txt") {
        eprintln!("skipped: strace cannot trace the binary here\n{run:?}");
        return;
    }
    let trace = sandbox.read_string("trace.txt");
    let lines: Vec<&str> = trace.lines().collect();
    let rename = lines
        .iter()
        .position(|l| l.contains("rename") && l.contains("o.csv"))
        .unwrap_or_else(|| panic!("no rename\n{trace}"));
    let dir = fs::canonicalize(sandbox.path()).unwrap();
    let temp_synced = lines[..rename].iter().any(|l| l.contains("sync(") && l.contains(".o.csv."));
    let dir_synced =
        lines[rename..].iter().any(|l| l.contains("fsync(") && l.contains(&format!("<{}>", dir.display())));
    assert!(temp_synced, "the temporary file is not synced before the rename\n{trace}");
    assert!(dir_synced, "the directory is not synced after the rename\n{trace}");
    assert_eq!(fs::read(sandbox.path().join("o.csv")).unwrap(), seed_csv(&sandbox));
}

/// Runs as `nobody` on a copy of the config it can reach ([`OtherUser`]: the checkout may be in
/// a 0700 directory).
#[test]
fn another_users_file_in_a_sticky_directory_is_refused_with_advice_that_would_help() {
    let other = match OtherUser::new() {
        Ok(other) => other,
        Err(reason) => {
            eprintln!("skipped: another_users_file_in_a_sticky_directory ({reason})");
            return;
        }
    };
    // Like /tmp: world-writable and sticky, the file world-writable but root's.
    let sandbox = other.sandbox(0o1777);
    let theirs = sandbox.write("theirs.csv", "old\n");
    fs::set_permissions(&theirs, fs::Permissions::from_mode(0o666)).unwrap();
    let config = other.share(std::path::Path::new(&seed_config()), "seed.toml");
    let before = sandbox.snapshot();
    let args = ["--config", &config, "-q", "--out", "theirs.csv"];
    let run = other.invocation(&args).dir(sandbox.path()).run();
    expect_refused_before_work(&sandbox, &run, &before, &["theirs.csv", "sticky directory", "choose another path"]);
    run.expect_stderr_lacks("chmod u+w").expect_stderr_lacks(&config);
}

#[test]
fn a_link_to_an_output_not_yet_written_is_the_same_file() {
    let sandbox = Sandbox::new();
    sandbox.write("c.toml", fs::read(seed_config()).unwrap());
    let link = |target: &str, name: &str| std::os::unix::fs::symlink(target, sandbox.path().join(name)).unwrap();
    link("o.csv", "sl.json");
    link("nonexist.csv", "dangling");
    fs::create_dir(sandbox.path().join("sub")).unwrap();
    link("../far.csv", "sub/up");
    link("sub/up", "two_hops");
    let cases: &[(&[&str], &[&str])] = &[
        (&["--out", "o.csv", "--summary", "sl.json"], &["--out o.csv", "--summary sl.json", "same file"]),
        (&["--out", "sl.json", "--summary", "o.csv"], &["--out sl.json", "--summary o.csv", "same file"]),
        (&["--out", "dangling", "--summary", "nonexist.csv"], &["--out dangling", "--summary nonexist.csv"]),
        (&["--out", "far.csv", "--plot", "two_hops"], &["--out far.csv", "--plot two_hops", "same file"]),
    ];
    for (outputs, expect) in cases {
        let mut args = vec!["--config", "c.toml"];
        args.extend_from_slice(outputs);
        let before = sandbox.snapshot();
        let run = sandbox.plan(&args);
        expect_refused_before_work(&sandbox, &run, &before, expect);
    }
}

#[test]
fn a_dangling_link_as_an_output_creates_the_file_it_points_to_and_stays_a_link() {
    let sandbox = Sandbox::new();
    let csv = seed_csv(&sandbox);
    std::os::unix::fs::symlink("missing.csv", sandbox.path().join("lnk2.csv")).unwrap();
    fs::create_dir(sandbox.path().join("sub")).unwrap();
    std::os::unix::fs::symlink("../made.json", sandbox.path().join("sub/s.json")).unwrap();
    let run = sandbox.plan(&["--config", &seed_config(), "-q", "--out", "lnk2.csv", "--summary", "sub/s.json"]);
    run.expect_code(0);
    let is_link = |name: &str| fs::symlink_metadata(sandbox.path().join(name)).unwrap().file_type().is_symlink();
    assert!(is_link("lnk2.csv"), "the link was replaced by a regular file\n{run:?}");
    assert!(is_link("sub/s.json"), "the link was replaced by a regular file\n{run:?}");
    assert_eq!(sandbox.read("missing.csv"), csv, "the file the link points to holds the trajectory");
    assert_eq!(json(&sandbox.read("made.json"))["status"], "optimal");
    assert_eq!(sandbox.entries(), ["lnk2.csv", "made.json", "missing.csv", "sub"], "no temporary files left");
    // A link into a directory that does not exist is refused before solving, naming the target.
    std::os::unix::fs::symlink("nodir/x.csv", sandbox.path().join("lost.csv")).unwrap();
    let before = sandbox.snapshot();
    let run = sandbox.plan(&["--config", &seed_config(), "-q", "--out", "lost.csv"]);
    expect_refused_before_work(&sandbox, &run, &before, &["nodir", "does not exist"]);
}

/// Makes a named pipe with mkfifo(1) (the tests need no `unsafe` of their own).
fn mkfifo(sandbox: &Sandbox, name: &str) -> String {
    let path = sandbox.file(name);
    let status = std::process::Command::new("mkfifo").arg(&path).status().expect("run mkfifo(1)");
    assert!(status.success(), "mkfifo {path} failed");
    path
}

/// A reader like `cat ff > out &`: opens the FIFO (waiting for a writer) and reads to the end.
fn fifo_reader(path: &str) -> std::sync::mpsc::Receiver<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    let path = path.to_string();
    std::thread::spawn(move || {
        let _ = tx.send(fs::read(&path).unwrap_or_default());
    });
    rx
}

/// Waits for `child` at most `limit`; kills it and returns `None` when it is still running.
fn wait_at_most(child: &mut std::process::Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn a_fifo_output_reaches_its_reader_whole_and_check_leaves_the_reader_waiting() {
    let sandbox = Sandbox::new();
    let csv = seed_csv(&sandbox);
    let ff = mkfifo(&sandbox, "ff");
    let reader = fifo_reader(&ff);
    // --check (and the run's own checks before solving) must not open the FIFO: that would end
    // the reader's wait with an empty file.
    let mut check = Invocation::new(&["--config", &seed_config(), "--check", "-q", "--out", &ff]).spawn();
    let checked = wait_at_most(&mut check, Duration::from_secs(60));
    assert_eq!(checked.and_then(|s| s.code()), Some(0), "--check --out FIFO did not finish with 0");
    assert!(reader.recv_timeout(Duration::from_millis(300)).is_err(), "--check opened the FIFO: its reader got EOF");
    let mut run = Invocation::new(&["--config", &seed_config(), "-q", "--out", &ff]).spawn();
    let status = wait_at_most(&mut run, Duration::from_secs(120));
    let got = reader.recv_timeout(Duration::from_secs(5)).unwrap_or_default();
    assert_eq!(status.and_then(|s| s.code()), Some(0), "plan --out FIFO did not finish with 0");
    assert_eq!(String::from_utf8_lossy(&got), String::from_utf8_lossy(&csv), "the reader must get the whole CSV");
    assert!(fs::symlink_metadata(&ff).unwrap().file_type().is_fifo(), "the FIFO was replaced");
}

#[test]
fn a_signal_while_waiting_for_a_fifo_reader_ends_the_run_and_writes_nothing() {
    use std::io::{BufRead, BufReader};
    for (signal, code, name) in [(libc::SIGTERM, 143, "SIGTERM"), (libc::SIGINT, 130, "SIGINT")] {
        let sandbox = Sandbox::new();
        let ff = mkfifo(&sandbox, "ff");
        let args = ["--config", &seed_config(), "--out", &ff, "--summary", "s.json"];
        let mut child = Invocation::new(&args).dir(sandbox.path()).envs(&[("PLAN_PAUSE", "fifo-wait")]).spawn();
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let lines = std::thread::spawn(move || {
            let mut all = String::new();
            for line in BufReader::new(stderr).lines() {
                let line = line.unwrap_or_default();
                if line.contains("reached PLAN_PAUSE=fifo-wait") {
                    let _ = tx.send(());
                }
                all.push_str(&line);
                all.push('\n');
            }
            all
        });
        let waiting = rx.recv_timeout(Duration::from_secs(120)).is_ok();
        if waiting {
            send_signal(&child, signal);
        }
        let status = wait_at_most(&mut child, Duration::from_secs(10));
        let stderr = if status.is_some() { lines.join().unwrap() } else { String::new() };
        assert!(waiting, "{name}: the run never started waiting for the FIFO's reader");
        assert_eq!(status.and_then(|s| s.code()), Some(code), "{name} while waiting for a reader\n{stderr}");
        assert!(stderr.contains(&format!("interrupted by {name}")), "{stderr}");
        assert_eq!(sandbox.entries(), ["ff"], "{name}: the summary or a temporary file was left\n{stderr}");
    }
}
