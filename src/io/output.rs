//! Output: the trajectory CSV, the JSON summary, and atomic file replacement.
//!
//! Writers take `impl Write` so their bytes are unit-testable; files are written to a temporary
//! file in the target directory, synced, and renamed over the target only when complete; streams
//! (standard output, `/dev/stderr`, `/dev/fd/N`) are written through their open descriptor.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use crate::io::paths::{self, Destination};
use crate::model::kinematics::{CONTROL_DIM, Control, STATE_DIM, State};
use crate::model::trajectory::Trajectory;

/// Columns of a CSV row: k, t, the state, the control.
pub(crate) const CSV_COLUMNS: usize = 2 + STATE_DIM + CONTROL_DIM;
/// Column of the state's first component (px).
const STATE_COLUMN: usize = 2;
/// Column of the control's first component (ax).
const CONTROL_COLUMN: usize = STATE_COLUMN + STATE_DIM;

/// The CSV header, fixed by the interface.
pub const CSV_HEADER: [&str; CSV_COLUMNS] = ["k", "t", "px", "py", "vx", "vy", "ax", "ay"];

/// One CSV row as numbers; `None` is an empty field (the last row's controls).
pub type Row = [Option<f64>; CSV_COLUMNS];

/// One CSV row: index k, time t, state x and the control in force (`None` on the last row).
pub fn row(k: usize, t: f64, x: State, u: Option<Control>) -> Row {
    let mut row = [None; CSV_COLUMNS];
    row[0] = Some(k as f64);
    row[1] = Some(t);
    for (cell, value) in row[STATE_COLUMN..CONTROL_COLUMN].iter_mut().zip(x.as_flattened()) {
        *cell = Some(*value);
    }
    if let Some(u) = u {
        for (cell, value) in row[CONTROL_COLUMN..].iter_mut().zip(u) {
            *cell = Some(value);
        }
    }
    row
}

/// The trajectory as CSV rows: row k holds x_k and the control applied on [t_k, t_{k+1}).
pub fn csv_rows(trajectory: &Trajectory) -> Vec<Row> {
    let z = trajectory.stages::<2>();
    (0..=trajectory.steps)
        .map(|k| row(k, trajectory.time(k), z.state(k), (k < trajectory.steps).then(|| z.control(k))))
        .collect()
}

/// Shortest text that parses back to the same f64 (Rust's `{:?}`), e.g. `0.25`, `-3.0`, `4.1e-32`.
pub(crate) fn format_float(x: f64) -> String {
    format!("{x:?}")
}

/// Writes the trajectory CSV. Deterministic: the same trajectory always gives the same bytes.
pub fn write_csv(out: impl Write, trajectory: &Trajectory) -> io::Result<()> {
    write_rows_csv(out, &csv_rows(trajectory))
}

/// Writes rows in the trajectory CSV format: the header `k,t,px,py,vx,vy,ax,ay`, `k` as an
/// integer, floats in their shortest round-trip form, empty fields for `None`.
pub fn write_rows_csv(out: impl Write, rows: &[Row]) -> io::Result<()> {
    write_rows_with_header(out, &CSV_HEADER, rows)
}

/// Writes rows of either dimension under `header` (a 2D or 3D trajectory CSV header): `k` as
/// the row's index, floats in their shortest round-trip form, empty fields for `None`.
pub fn write_rows_with_header<const C: usize>(
    out: impl Write,
    header: &[&str; C],
    rows: &[[Option<f64>; C]],
) -> io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(header).map_err(csv_io_error)?;
    let mut fields: Vec<String> = Vec::with_capacity(C);
    for (k, row) in rows.iter().enumerate() {
        fields.clear();
        fields.push(k.to_string());
        fields.extend(row[1..].iter().map(|v| v.map_or_else(String::new, format_float)));
        w.write_record(&fields).map_err(csv_io_error)?;
    }
    w.flush()?;
    Ok(())
}

/// The I/O error inside a CSV error as it was (so a broken pipe stays `BrokenPipe`).
pub(crate) fn csv_io_error(e: csv::Error) -> io::Error {
    if !matches!(e.kind(), csv::ErrorKind::Io(_)) {
        return io::Error::other(e);
    }
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        _ => unreachable!("checked above"),
    }
}

/// Reads at most `limit` bytes of a file (`-`: standard input); `None` when it holds more (it is
/// not read further).
pub(crate) fn read_bounded(path: &Path, limit: u64) -> io::Result<Option<Vec<u8>>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    if path.as_os_str() == "-" {
        std::io::stdin().lock().take(limit + 1).read_to_end(&mut bytes)?;
    } else {
        File::open(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    }
    Ok((bytes.len() as u64 <= limit).then_some(bytes))
}

/// Writes any serialisable value as pretty JSON with a trailing newline.
pub fn write_json(mut out: impl Write, value: &impl Serialize) -> io::Result<()> {
    serde_json::to_writer_pretty(&mut out, value)?;
    out.write_all(b"\n")?;
    out.flush()
}

/// Why the staging file beside `target` could not be made, worded for the user: the directory
/// and what would help, never the hidden temporary file's own name.
fn temp_file_error(what: &'static str, target: &Path, dir: &Path, e: io::Error) -> OutputError {
    let path = target.to_path_buf();
    if e.kind() == io::ErrorKind::PermissionDenied {
        let shown = dir.display();
        let reason = match std::fs::metadata(dir).map(|m| m.uid()) {
            Ok(uid) if uid != crate::io::os::effective_uid() => format!(
                "the directory {shown} is not writable for this user (Permission denied) and belongs to another (uid {uid}); choose another path"
            ),
            _ => format!(
                "the directory {shown} is not writable for this user (Permission denied); make it writable (chmod u+w {shown}) or choose another path"
            ),
        };
        return OutputError::ReadOnly { what, path, reason };
    }
    // tempfile's error names the temporary file; keep only what went wrong.
    OutputError::Create { what, path, source: io::Error::from(e.kind()) }
}

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {what} to {path}: directory {dir} does not exist; create it or choose another path")]
    MissingDirectory { what: &'static str, path: PathBuf, dir: PathBuf },
    #[error("cannot write {what} to {path}: {source}")]
    Create { what: &'static str, path: PathBuf, source: io::Error },
    /// `reason` says why and what would help (see [`paths::may_replace`]).
    #[error("cannot write {what} to {path}: {reason}")]
    ReadOnly { what: &'static str, path: PathBuf, reason: String },
    #[error("cannot write {what} to {path}: {source}; the previous file (if any) is unchanged")]
    Write { what: &'static str, path: PathBuf, source: io::Error },
    #[error("wrote {what} to {path}, but cannot sync its directory: {source}; it may not survive a crash")]
    Sync { what: &'static str, path: PathBuf, source: io::Error },
    #[error("cannot write {what} to standard output: {source}")]
    Stdout { what: &'static str, source: io::Error },
    #[error("cannot write {what} to {path}: {source}")]
    Device { what: &'static str, path: PathBuf, source: io::Error },
    /// The reader of a pipe went away (`plan | head`): the run ends quietly, as Unix tools do.
    #[error("cannot write {what}: the reading end of the pipe was closed")]
    BrokenPipe { what: &'static str },
    /// SIGINT or SIGTERM arrived before anything became visible; nothing was written.
    #[error("interrupted before writing the outputs")]
    Interrupted,
}

/// An output whose temporary file already exists in the target directory, so that an unwritable
/// destination is reported before any solving. Dropping it without `commit` removes the
/// temporary file and leaves the target untouched.
///
/// Targets that exist but are not regular files (`/dev/null`, a FIFO, a terminal) are opened
/// and written directly at commit: renaming a temporary file over them would replace the device
/// node itself. Streams (standard output, `/dev/stderr`, `/dev/fd/N`) are written through the
/// open descriptor, so a shell redirection (`>>log`) is appended to, not replaced.
#[derive(Debug)]
pub enum PendingOutput {
    Stdout { what: &'static str },
    Descriptor { what: &'static str, fd: i32, path: PathBuf },
    File { what: &'static str, target: PathBuf, temp: tempfile::NamedTempFile, replaces: bool },
    Special { what: &'static str, target: PathBuf },
}

impl PendingOutput {
    pub fn prepare(what: &'static str, destination: &Destination) -> Result<PendingOutput, OutputError> {
        let mut target = match destination {
            Destination::Stdout => {
                paths::fd_writable(1).map_err(|source| OutputError::Stdout { what, source })?;
                return Ok(PendingOutput::Stdout { what });
            }
            Destination::Descriptor { fd, path } => {
                paths::fd_writable(*fd).map_err(|source| OutputError::Device {
                    what,
                    path: path.clone(),
                    source: io::Error::new(source.kind(), format!("plan's file descriptor {fd}: {source}")),
                })?;
                return Ok(PendingOutput::Descriptor { what, fd: *fd, path: path.clone() });
            }
            Destination::File(path) => path.clone(),
        };
        let mut replaces = false;
        if let Ok(meta) = std::fs::metadata(&target) {
            if meta.file_type().is_fifo() {
                // Opening a FIFO here would complete its reader's open(2), and closing it again
                // would hand the reader an end of file before any data: check the permission
                // with access(2) instead, and open it once, at publish time.
                let c_path = std::ffi::CString::new(target.as_os_str().as_bytes())
                    .map_err(|e| OutputError::Create { what, path: target.clone(), source: e.into() })?;
                crate::io::os::may_write(&c_path).map_err(|source| OutputError::Create {
                    what,
                    path: target.clone(),
                    source,
                })?;
                return Ok(PendingOutput::Special { what, target });
            }
            if !meta.is_file() && !meta.is_dir() {
                // Fail now, not after solving, when the device cannot be opened for writing.
                std::fs::OpenOptions::new().write(true).open(&target).map_err(|source| OutputError::Create {
                    what,
                    path: target.clone(),
                    source,
                })?;
                return Ok(PendingOutput::Special { what, target });
            }
            // Through a symbolic link: replace the file it points to, not the link.
            if std::fs::symlink_metadata(&target).is_ok_and(|m| m.file_type().is_symlink()) {
                target = std::fs::canonicalize(&target).map_err(|source| OutputError::Create {
                    what,
                    path: target.clone(),
                    source,
                })?;
            }
            if meta.is_file() {
                paths::may_replace(&target).map_err(|reason| OutputError::ReadOnly {
                    what,
                    path: target.clone(),
                    reason,
                })?;
                replaces = true;
            }
        }
        // A dangling symbolic link: create the file it points to and keep the link, as the shell's
        // `>` and `tee` do (open(2) with O_CREAT follows it), rather than replace the link itself.
        if std::fs::symlink_metadata(&target).is_ok_and(|m| m.file_type().is_symlink())
            && std::fs::metadata(&target).is_err()
        {
            target = paths::link_target(&target).map_err(|source| OutputError::Create {
                what,
                path: target.clone(),
                source,
            })?;
        }
        let dir = parent_dir(&target);
        if !dir.is_dir() {
            return Err(OutputError::MissingDirectory { what, path: target, dir });
        }
        if target.is_dir() {
            let source = io::Error::new(io::ErrorKind::IsADirectory, "it is a directory");
            return Err(OutputError::Create { what, path: target, source });
        }
        let mut prefix = std::ffi::OsString::from(".");
        prefix.push(target.file_name().unwrap_or_default());
        prefix.push(".");
        // Mode 0666 at creation: the kernel applies the umask, as for `touch`.
        let temp = tempfile::Builder::new()
            .prefix(&prefix)
            .suffix(".tmp")
            .permissions(std::fs::Permissions::from_mode(0o666))
            .tempfile_in(&dir)
            .map_err(|e| temp_file_error(what, &target, &dir, e))?;
        Ok(PendingOutput::File { what, target, temp, replaces })
    }

    /// Writes the content to the temporary file and syncs it to disk (streams are deferred to
    /// `publish`), without touching the target yet. Stage every output first, then publish them
    /// together, so a failure in one (a full disk) leaves every target as it was.
    pub fn stage<'a>(
        self,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()> + 'a,
    ) -> Result<StagedOutput<'a>, OutputError> {
        let (what, sink) = match self {
            PendingOutput::Stdout { what } => (what, Sink::Stdout),
            PendingOutput::Descriptor { what, fd, path } => (what, Sink::Descriptor { fd, path }),
            PendingOutput::Special { what, target } => (what, Sink::Device(target)),
            PendingOutput::File { what, target, temp, replaces } => {
                let fail = |source| OutputError::Write { what, path: target.clone(), source };
                {
                    let mut w = BufWriter::new(temp.as_file());
                    write(&mut w).map_err(fail)?;
                    w.flush().map_err(fail)?;
                }
                if replaces {
                    keep_mode(temp.as_file(), &target).map_err(fail)?;
                }
                temp.as_file().sync_all().map_err(fail)?;
                return Ok(StagedOutput::File { what, target, temp });
            }
        };
        Ok(StagedOutput::Stream { what, sink, write: Box::new(write) })
    }

    /// Stages and publishes one output.
    pub fn commit(self, write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), OutputError> {
        publish(vec![self.stage(write)?], None)
    }
}

fn parent_dir(target: &Path) -> PathBuf {
    match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes one output's content; deferred for streams until `publish`.
pub(crate) type ContentWriter<'a> = Box<dyn FnOnce(&mut dyn Write) -> io::Result<()> + 'a>;

/// Where a stream output is written at publish time.
pub enum Sink {
    Stdout,
    /// One of plan's open descriptors, named by `path` on the command line.
    Descriptor {
        fd: i32,
        path: PathBuf,
    },
    /// A device or FIFO, opened and written in place.
    Device(PathBuf),
}

/// An output whose content is complete in its temporary file (or, for streams and devices,
/// ready to be written), but not yet visible at the target.
pub enum StagedOutput<'a> {
    Stream { what: &'static str, sink: Sink, write: ContentWriter<'a> },
    File { what: &'static str, target: PathBuf, temp: tempfile::NamedTempFile },
}

/// Makes staged outputs visible: streams first (the only writes that can still fail for want of
/// space), then the renames, then a sync of each directory renamed into. Temporary files of
/// outputs not reached are removed on drop.
///
/// `stop` is checked at the last moment before the first visible write: when SIGINT or SIGTERM
/// has set it, nothing is written and the result is [`OutputError::Interrupted`]. After that
/// point a signal no longer stops the run: its outputs are complete.
pub fn publish(staged: Vec<StagedOutput<'_>>, stop: Option<&AtomicBool>) -> Result<(), OutputError> {
    #[cfg(debug_assertions)]
    crate::solver::fault::pause("before-publish", stop);
    if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
        return Err(OutputError::Interrupted);
    }
    let (streams, files): (Vec<_>, Vec<_>) = staged.into_iter().partition(|s| matches!(s, StagedOutput::Stream { .. }));
    for stream in streams {
        let StagedOutput::Stream { what, sink, write } = stream else { unreachable!("partitioned") };
        let pipe = |source: io::Error, other: &dyn Fn(io::Error) -> OutputError| {
            if source.kind() == io::ErrorKind::BrokenPipe { OutputError::BrokenPipe { what } } else { other(source) }
        };
        match sink {
            Sink::Stdout => {
                let stdout = io::stdout();
                let mut lock = stdout.lock();
                write(&mut lock)
                    .and_then(|()| lock.flush())
                    .map_err(|e| pipe(e, &|source| OutputError::Stdout { what, source }))?;
            }
            Sink::Descriptor { fd, path } => {
                // `prepare` checked that `fd` is open for writing; nothing closes it in between.
                crate::io::os::with_descriptor(fd, |file| {
                    let mut w = BufWriter::new(file);
                    write(&mut w).and_then(|()| w.flush())
                })
                .map_err(|e| pipe(e, &|source| OutputError::Device { what, path: path.clone(), source }))?;
            }
            Sink::Device(path) => {
                let fail = |source| OutputError::Device { what, path: path.clone(), source };
                let file = if std::fs::metadata(&path).is_ok_and(|m| m.file_type().is_fifo()) {
                    open_fifo(&path, stop).map_err(|e| e.map_or(OutputError::Interrupted, fail))?
                } else {
                    std::fs::OpenOptions::new().write(true).open(&path).map_err(fail)?
                };
                let mut w = BufWriter::new(file);
                write(&mut w).and_then(|()| w.flush()).map_err(|e| pipe(e, &fail))?;
            }
        }
    }
    let mut renamed: Vec<(&'static str, PathBuf)> = Vec::new();
    for file in files {
        let StagedOutput::File { what, target, temp } = file else { unreachable!("partitioned") };
        temp.persist(&target).map_err(|e| OutputError::Write { what, path: target.clone(), source: e.error })?;
        renamed.push((what, target));
    }
    // The renames are durable only once their directory entries are on disk.
    let mut synced: Vec<PathBuf> = Vec::new();
    for (what, target) in renamed {
        let dir = parent_dir(&target);
        if synced.contains(&dir) {
            continue;
        }
        sync_directory(&dir).map_err(|source| OutputError::Sync { what, path: target.clone(), source })?;
        synced.push(dir);
    }
    Ok(())
}

/// How often a FIFO without a reader is tried again while publishing waits for one.
const FIFO_RETRY: std::time::Duration = std::time::Duration::from_millis(20);

/// Opens the FIFO `path` for writing once a reader has it open, as the shell's `>` does, but
/// never blocked in open(2) (where SIGINT and SIGTERM, whose handlers restart system calls, could
/// not end the run): `O_NONBLOCK` open attempts fail with `ENXIO` while no reader is there, and
/// `stop` is checked between them (`Err(None)`: interrupted, nothing written). The descriptor is
/// then made blocking, so the reader sees exactly one writer and the whole content.
fn open_fifo(path: &Path, stop: Option<&AtomicBool>) -> Result<File, Option<io::Error>> {
    let mut announced = false;
    loop {
        match std::fs::OpenOptions::new().write(true).custom_flags(libc::O_NONBLOCK).open(path) {
            Ok(file) => {
                crate::io::os::set_blocking(&file).map_err(Some)?;
                return Ok(file);
            }
            Err(e) if e.raw_os_error() == Some(libc::ENXIO) => {
                if !announced {
                    #[cfg(debug_assertions)]
                    crate::solver::fault::announce("fifo-wait");
                    announced = true;
                }
                if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                    return Err(None);
                }
                std::thread::sleep(FIFO_RETRY);
            }
            Err(e) => return Err(Some(e)),
        }
    }
}

/// fsync(2) on a directory; file systems that cannot sync directories (EINVAL) are not an error.
pub(crate) fn sync_directory(dir: &Path) -> io::Result<()> {
    match File::open(dir).and_then(|d| d.sync_all()) {
        Err(e) if e.raw_os_error() == Some(libc::EINVAL) => Ok(()),
        other => other,
    }
}

/// A replaced output keeps the mode of the file it replaces (a new one has 0666 minus the umask,
/// from its creation).
fn keep_mode(file: &File, target: &Path) -> io::Result<()> {
    let mode = std::fs::metadata(target)?.permissions().mode();
    file.set_permissions(std::fs::Permissions::from_mode(mode & 0o7777))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_bytes_are_exact() {
        let trajectory =
            Trajectory { steps: 1, dt: 0.25, z: vec![0.0, 0.0, 0.0, 0.0, 1.5, -3.0, 0.046875, -0.09375, 0.375, -0.75] };
        let mut bytes = Vec::new();
        write_csv(&mut bytes, &trajectory).unwrap();
        assert_eq!(
            String::from_utf8(bytes).unwrap(),
            "k,t,px,py,vx,vy,ax,ay\n0,0.0,0.0,0.0,0.0,0.0,1.5,-3.0\n1,0.25,0.046875,-0.09375,0.375,-0.75,,\n"
        );
    }

    #[test]
    fn floats_round_trip() {
        for x in [0.1 + 0.2, 1e-300, -4.1144632942e-32, 12.378874000000001, f64::MAX, 5e-324] {
            assert_eq!(format_float(x).parse::<f64>().unwrap(), x);
        }
    }

    #[test]
    fn json_is_pretty_with_newline() {
        let mut bytes = Vec::new();
        write_json(&mut bytes, &serde_json::json!({"a": 1.5})).unwrap();
        assert_eq!(String::from_utf8(bytes).unwrap(), "{\n  \"a\": 1.5\n}\n");
    }

    #[test]
    fn pending_file_is_invisible_until_commit_and_removed_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        std::fs::write(&target, "old").unwrap();
        let pending = PendingOutput::prepare("the trajectory", &Destination::File(target.clone())).unwrap();
        drop(pending);
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "temporary file left behind");
        let pending = PendingOutput::prepare("the trajectory", &Destination::File(target.clone())).unwrap();
        pending.commit(|w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn device_targets_are_written_in_place_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let pending = PendingOutput::prepare("the trajectory", &Destination::File("/dev/null".into())).unwrap();
        assert!(matches!(pending, PendingOutput::Special { .. }));
        pending.commit(|w| w.write_all(b"discarded")).unwrap();
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device(), "/dev/null was replaced");
        // /dev/full accepts the open but every write fails with ENOSPC: an error, not a panic.
        if std::path::Path::new("/dev/full").exists() {
            let pending = PendingOutput::prepare("the trajectory", &Destination::File("/dev/full".into())).unwrap();
            let err = pending.commit(|w| w.write_all(&[b'x'; 65536])).unwrap_err();
            assert!(err.to_string().contains("/dev/full"), "{err}");
        }
    }

    #[test]
    fn symlinked_target_replaces_the_file_it_points_to() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.csv");
        let link = dir.path().join("link.csv");
        std::fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink(&real, &link).unwrap();
        PendingOutput::prepare("the trajectory", &Destination::File(link.clone()))
            .unwrap()
            .commit(|w| w.write_all(b"new"))
            .unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
    }

    #[test]
    fn missing_directory_is_reported() {
        let err =
            PendingOutput::prepare("the trajectory", &Destination::File("/nonexistent/dir/x.csv".into())).unwrap_err();
        assert!(matches!(err, OutputError::MissingDirectory { .. }), "{err}");
    }

    #[test]
    fn a_stop_flag_set_before_publishing_writes_nothing_and_removes_the_temporary_files() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        std::fs::write(&target, "old").unwrap();
        let staged = vec![
            PendingOutput::prepare("the trajectory", &Destination::File(target.clone()))
                .unwrap()
                .stage(|w| w.write_all(b"new"))
                .unwrap(),
            PendingOutput::prepare("the summary", &Destination::File(dir.path().join("s.json")))
                .unwrap()
                .stage(|w| w.write_all(b"{}"))
                .unwrap(),
        ];
        let stop = AtomicBool::new(true);
        assert!(matches!(publish(staged, Some(&stop)), Err(OutputError::Interrupted)));
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "temporary files left behind");
    }

    #[test]
    fn a_replaced_file_keeps_its_mode() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        std::fs::write(&target, "old").unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o604)).unwrap();
        PendingOutput::prepare("the trajectory", &Destination::File(target.clone()))
            .unwrap()
            .commit(|w| w.write_all(b"new"))
            .unwrap();
        assert_eq!(std::fs::metadata(&target).unwrap().permissions().mode() & 0o7777, 0o604);
    }

    #[test]
    fn a_descriptor_is_written_through_not_replaced_and_a_closed_pipe_is_a_broken_pipe() {
        use std::os::fd::AsRawFd;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log");
        std::fs::write(&path, "old\n").unwrap();
        let log = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        let destination = Destination::Descriptor { fd: log.as_raw_fd(), path: path.clone() };
        PendingOutput::prepare("the summary", &destination).unwrap().commit(|w| w.write_all(b"new\n")).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\nnew\n");

        let (reader, writer) = crate::io::os::pipe();
        drop(reader);
        let destination = Destination::Descriptor { fd: writer.as_raw_fd(), path: "/dev/fd/N".into() };
        let err =
            PendingOutput::prepare("the trajectory", &destination).unwrap().commit(|w| w.write_all(b"x")).unwrap_err();
        assert!(matches!(err, OutputError::BrokenPipe { .. }), "{err}");
    }
}
