//! Output: the trajectory CSV, the JSON summary, and atomic file replacement.
//!
//! Writers take `impl Write` so their bytes are unit-testable; files are written to a temporary
//! file in the target directory, synced, and renamed over the target only when complete; streams
//! (standard output, `/dev/stderr`, `/dev/fd/N`) are written through their open descriptor.
//!
//! A signal may end the process at any moment (the binary's signal thread, through
//! [`end_now`]): every temporary file staged here is registered so that it can be removed
//! first, and the renames that publish the outputs are one [`whole`] step, which the end waits
//! for. So a signal leaves either every output published or none, and no temporary file.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};

use serde::Serialize;

use crate::io::paths::{self, Destination};
use crate::model::kinematics::{CONTROL_DIM, Control, DIM, STATE_DIM, State};
use crate::model::trajectory::Trajectory;

/// Columns of a 2D CSV row: k, t, the state, the control.
pub(crate) const CSV_COLUMNS: usize = 2 + STATE_DIM + CONTROL_DIM;

/// The 2D CSV header, fixed by the interface ([`csv_header`] of `D` = 2).
pub const CSV_HEADER: [&str; CSV_COLUMNS] = ["k", "t", "px", "py", "vx", "vy", "ax", "ay"];
/// The 3D CSV header: the 2D one with a z column per quantity ([`csv_header`] of `D` = 3).
const CSV_HEADER_3D: [&str; 11] = ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"];

/// The trajectory CSV header of a plan in `D` dimensions (D ∈ {2, 3}): `k,t`, the positions,
/// the velocities, the controls, an axis each (the double integrator's, and the columns every
/// reader reads).
pub fn csv_header<const D: usize>() -> &'static [&'static str] {
    const { assert!(D == 2 || D == 3, "a trajectory CSV has 2 or 3 axes") };
    if D == 2 { &CSV_HEADER } else { &CSV_HEADER_3D }
}

/// The jerk and snap models' headers: the acceleration's columns (now the state's acceleration,
/// on every row), then `jx,jy[,jz]` and for snap `sx,sy[,sz]`; the input's columns are the last D.
const CSV_HEADER_JERK: [&str; 10] = ["k", "t", "px", "py", "vx", "vy", "ax", "ay", "jx", "jy"];
const CSV_HEADER_JERK_3D: [&str; 14] =
    ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz"];
const CSV_HEADER_SNAP: [&str; 12] = ["k", "t", "px", "py", "vx", "vy", "ax", "ay", "jx", "jy", "sx", "sy"];
const CSV_HEADER_SNAP_3D: [&str; 17] =
    ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "sx", "sy", "sz"];

/// The trajectory CSV header of a chain of `order` links in `D` dimensions: [`csv_header`] for
/// the double integrator, with the jerk (and snap) columns after the acceleration's otherwise.
pub fn csv_header_of<const D: usize>(order: usize) -> &'static [&'static str] {
    match (order, D) {
        (3, 2) => &CSV_HEADER_JERK,
        (3, _) => &CSV_HEADER_JERK_3D,
        (4, 2) => &CSV_HEADER_SNAP,
        (4, _) => &CSV_HEADER_SNAP_3D,
        _ => csv_header::<D>(),
    }
}

/// Cells of a row of the largest dimension and order a trajectory CSV has (3, snap).
const MAX_COLUMNS: usize = 2 + 5 * 3;

/// One trajectory CSV row of a plan in `D` dimensions as numbers: `k`, `t`, then the position,
/// velocity and control (the row's `2 + 3·D` cells, indexed as the header's columns: `row[0]`
/// is k, `row[2]` px); `None` is an empty field (the last row's controls). The cells are kept in
/// an array sized for the largest dimension, so a row of any `D` is one slice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row<const D: usize = DIM> {
    cells: [Option<f64>; MAX_COLUMNS],
    /// Cells used: [`Self::COLUMNS`], or more with jerk or snap input (2 + (order + 1)·D).
    len: usize,
}

impl<const D: usize> Row<D> {
    /// The double integrator's number of cells, its header's length: the columns every reader
    /// (`--compare`, the warm start) reads.
    pub const COLUMNS: usize = 2 + 3 * D;

    /// A row of empty cells.
    pub fn empty() -> Row<D> {
        const { assert!(D == 2 || D == 3, "a trajectory CSV has 2 or 3 axes") };
        Row { cells: [None; MAX_COLUMNS], len: Self::COLUMNS }
    }

    /// The row of `cells`, in the header's order ([`Self::COLUMNS`] of them, or a jerk or snap
    /// model's 2 + 4·D or 2 + 5·D).
    pub fn from_cells(cells: &[Option<f64>]) -> Row<D> {
        assert!([3, 4, 5].iter().any(|l| cells.len() == 2 + l * D), "a row of {} cells", Self::COLUMNS);
        let mut row = Row::empty();
        row.len = cells.len();
        row.cells[..cells.len()].copy_from_slice(cells);
        row
    }

    /// The first [`Self::COLUMNS`] cells (k, t, position, velocity, acceleration): what
    /// `--compare` compares of a jerk or snap model's row.
    pub fn kinematic(&self) -> Row<D> {
        Row::from_cells(&self.cells[..Self::COLUMNS])
    }

    /// The cells in the header's order.
    pub fn as_slice(&self) -> &[Option<f64>] {
        &self.cells[..self.len]
    }

    /// The cells in the header's order.
    pub fn cells(&self) -> impl Iterator<Item = Option<f64>> + '_ {
        self.as_slice().iter().copied()
    }
}

impl<const D: usize> std::ops::Index<usize> for Row<D> {
    type Output = Option<f64>;
    fn index(&self, c: usize) -> &Option<f64> {
        &self.as_slice()[c]
    }
}

impl<const D: usize> std::ops::IndexMut<usize> for Row<D> {
    fn index_mut(&mut self, c: usize) -> &mut Option<f64> {
        let len = self.len;
        &mut self.cells[..len][c]
    }
}

/// One CSV row: index k, time t, state x and the control in force (`None` on the last row);
/// the state's links and then the input, so a jerk model's row is p, v, a, j.
pub fn row<const D: usize>(k: usize, t: f64, x: State<D>, u: Option<Control<D>>) -> Row<D> {
    let mut row = Row::empty();
    row.len = 2 + (x.order() + 1) * D;
    row[0] = Some(k as f64);
    row[1] = Some(t);
    for (c, &value) in x.as_flattened().iter().enumerate() {
        row[2 + c] = Some(value);
    }
    for (c, value) in u.into_iter().flatten().enumerate() {
        row[2 + x.order() * D + c] = Some(value);
    }
    row
}

/// The trajectory of a plan in `D` dimensions as CSV rows: row k holds x_k and the control
/// applied on [t_k, t_{k+1}).
pub fn csv_rows<const D: usize>(trajectory: &Trajectory) -> Vec<Row<D>> {
    let z = trajectory.stages::<D>();
    (0..=trajectory.steps)
        .map(|k| row(k, trajectory.time(k), z.state(k), (k < trajectory.steps).then(|| z.control(k))))
        .collect()
}

/// Shortest text that parses back to the same f64 (Rust's `{:?}`), e.g. `0.25`, `-3.0`, `4.1e-32`.
pub(crate) fn format_float(x: f64) -> String {
    format!("{x:?}")
}

/// Writes the trajectory CSV of a 2D plan. Deterministic: the same trajectory always gives the
/// same bytes.
pub fn write_csv(out: impl Write, trajectory: &Trajectory) -> io::Result<()> {
    write_rows_csv(out, &csv_rows::<2>(trajectory))
}

/// Writes rows in the trajectory CSV format of their dimension: the header ([`csv_header`],
/// `k,t,px,py,vx,vy,ax,ay` in 2D), `k` as the row's index, floats in their shortest round-trip
/// form, empty fields for `None`.
pub fn write_rows_csv<const D: usize>(out: impl Write, rows: &[Row<D>]) -> io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let len = rows.first().map_or(Row::<D>::COLUMNS, |r| r.as_slice().len());
    w.write_record(csv_header_of::<D>((len - 2) / D - 1)).map_err(csv_io_error)?;
    let mut fields: Vec<String> = Vec::with_capacity(len);
    for (k, row) in rows.iter().enumerate() {
        fields.clear();
        fields.push(k.to_string());
        fields.extend(row.cells().skip(1).map(|v| v.map_or_else(String::new, format_float)));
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
    File { what: &'static str, target: PathBuf, temp: StagedTemp, replaces: bool },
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
        let temp = StagedTemp::create(&dir, &prefix).map_err(|e| temp_file_error(what, &target, &dir, e))?;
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
                    let mut w = BufWriter::new(temp.file());
                    write(&mut w).map_err(fail)?;
                    w.flush().map_err(fail)?;
                }
                if replaces {
                    keep_mode(temp.file(), &target).map_err(fail)?;
                }
                temp.file().sync_all().map_err(fail)?;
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
    File { what: &'static str, target: PathBuf, temp: StagedTemp },
}

/// Makes staged outputs visible: streams first (the only writes that can still fail for want of
/// space), then the renames, then a sync of each directory renamed into. Temporary files of
/// outputs not reached are removed on drop.
///
/// `stop` is checked at the last moment before the first visible write: when SIGINT or SIGTERM
/// has set it, nothing is written and the result is [`OutputError::Interrupted`]. A signal that
/// ends the process ([`end_now`]) while a stream is written cuts that stream short (and says so)
/// with no file renamed; the renames are one [`whole`] step, after which the outputs are
/// published and a signal no longer ends the run: its outputs are complete.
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
                EXITS.streaming(what);
                let stdout = io::stdout();
                let mut lock = stdout.lock();
                write(&mut lock)
                    .and_then(|()| lock.flush())
                    .map_err(|e| pipe(e, &|source| OutputError::Stdout { what, source }))?;
            }
            Sink::Descriptor { fd, path } => {
                // `prepare` checked that `fd` is open for writing; nothing closes it in between.
                EXITS.streaming(what);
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
                EXITS.streaming(what);
                let mut w = BufWriter::new(file);
                write(&mut w).and_then(|()| w.flush()).map_err(|e| pipe(e, &fail))?;
            }
        }
    }
    // Every rename, or (a failure) those before it: a signal waits until they are done.
    let renamed = whole(|| -> Result<Vec<(&'static str, PathBuf)>, OutputError> {
        let mut renamed = Vec::new();
        for file in files {
            let StagedOutput::File { what, target, temp } = file else { unreachable!("partitioned") };
            temp.persist(&target).map_err(|source| OutputError::Write { what, path: target.clone(), source })?;
            renamed.push((what, target));
            // Test hook: one output renamed, the others not yet; a signal now must wait.
            #[cfg(debug_assertions)]
            if renamed.len() == 1 {
                crate::solver::fault::pause("mid-publish", Some(&EXITS.waiting));
            }
        }
        EXITS.published();
        Ok(renamed)
    })?;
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

/// A temporary file staged for an output, registered so that a signal ending the process
/// removes it ([`end_now`]); dropping it removes it too.
#[derive(Debug)]
pub struct StagedTemp {
    /// `None` once persisted.
    temp: Option<tempfile::NamedTempFile>,
    id: u64,
}

impl StagedTemp {
    /// Creates `dir/PREFIX…tmp` (mode 0666 minus the umask) and registers it, in one step: a
    /// signal ending the process meanwhile finds it registered, or it is never created.
    fn create(dir: &Path, prefix: &std::ffi::OsStr) -> io::Result<StagedTemp> {
        let mut state = EXITS.open();
        let temp = tempfile::Builder::new()
            .prefix(prefix)
            .suffix(".tmp")
            .permissions(std::fs::Permissions::from_mode(0o666))
            .tempfile_in(dir)?;
        let id = Exits::register(&mut state, temp.path().to_path_buf());
        Ok(StagedTemp { temp: Some(temp), id })
    }

    fn file(&self) -> &File {
        self.temp.as_ref().expect("present until persisted").as_file()
    }

    /// Renames the file over `target` (inside a [`whole`] step, which a signal waits for).
    fn persist(mut self, target: &Path) -> io::Result<()> {
        let temp = self.temp.take().expect("present until persisted");
        match temp.persist(target) {
            Ok(_) => Ok(()),
            Err(e) => {
                self.temp = Some(e.file); // removed on drop
                Err(e.error)
            }
        }
    }
}

impl Drop for StagedTemp {
    fn drop(&mut self) {
        // Removed and unregistered in one step, so that a signal never misses it.
        let mut state = EXITS.lock();
        drop(self.temp.take());
        state.staged.retain(|(id, _)| *id != self.id);
    }
}

/// Where the outputs of this process stand, for a signal that ends it (see the module note).
/// One per process ([`EXITS`]); the unit tests make their own.
struct Exits {
    state: Mutex<ExitState>,
    /// Signalled when a [`whole`] step ends.
    changed: Condvar,
    /// Raised while [`Exits::end`] waits for a step (a debug pause point inside one waits for it).
    waiting: AtomicBool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Outputs may be staged; a signal ends the process with nothing published.
    Open,
    /// The outputs are published: a signal no longer ends the run, which finishes by itself.
    Published,
    /// The run is returning its own exit code ([`settle`]): a signal no longer ends it.
    Settled,
    /// A signal is ending the process ([`end_now`]): nothing more is staged or published.
    Ending,
}

struct ExitState {
    /// The temporary files staged and not yet renamed or removed, by id.
    staged: Vec<(u64, PathBuf)>,
    next: u64,
    /// How many [`whole`] steps are under way.
    busy: usize,
    phase: Phase,
    /// The stream output being written, if publishing has begun writing one.
    stream: Option<&'static str>,
}

static EXITS: Exits = Exits::new();

/// What [`end_now`] found: the process may end now.
#[derive(Debug)]
pub struct Ending {
    /// The stream output that was being written (it may be cut short), if any.
    pub stream: Option<&'static str>,
}

impl Exits {
    const fn new() -> Exits {
        Exits {
            state: Mutex::new(ExitState { staged: Vec::new(), next: 0, busy: 0, phase: Phase::Open, stream: None }),
            changed: Condvar::new(),
            waiting: AtomicBool::new(false),
        }
    }

    fn lock(&self) -> MutexGuard<'_, ExitState> {
        self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The state, unless the process is ending: then this thread waits for the end.
    fn open(&self) -> MutexGuard<'_, ExitState> {
        let state = self.lock();
        if state.phase == Phase::Ending {
            drop(state);
            wait_for_the_end();
        }
        state
    }

    /// Registers a staged file (called with the state held while the file is created).
    fn register(state: &mut ExitState, path: PathBuf) -> u64 {
        let id = state.next;
        state.next += 1;
        state.staged.push((id, path));
        id
    }

    fn streaming(&self, what: &'static str) {
        self.open().stream = Some(what);
    }

    fn published(&self) {
        let mut state = self.open();
        state.stream = None;
        state.phase = Phase::Published;
    }

    /// See [`whole`].
    fn step<T>(&self, step: impl FnOnce() -> T) -> T {
        self.open().busy += 1;
        struct Done<'a>(&'a Exits);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.lock().busy -= 1;
                self.0.changed.notify_all();
            }
        }
        let _done = Done(self);
        step()
    }

    /// See [`end_now`].
    fn end(&self) -> Option<Ending> {
        let mut state = self.lock();
        while state.busy > 0 {
            self.waiting.store(true, Ordering::SeqCst);
            state = self.changed.wait(state).unwrap_or_else(|poisoned| poisoned.into_inner());
        }
        self.waiting.store(false, Ordering::SeqCst);
        if state.phase != Phase::Open {
            return None;
        }
        state.phase = Phase::Ending;
        for (_, path) in state.staged.drain(..) {
            let _ = std::fs::remove_file(path);
        }
        Some(Ending { stream: state.stream })
    }

    /// See [`settle`].
    fn settle(&self) {
        let mut state = self.open();
        if state.phase == Phase::Open {
            state.phase = Phase::Settled;
        }
    }
}

/// The process is ending (a signal thread is removing the staged files and will exit it): this
/// thread does nothing more.
fn wait_for_the_end() -> ! {
    loop {
        std::thread::park();
    }
}

/// Runs `step` so that a signal never ends the process in its middle: [`end_now`] waits until
/// it is done (a journal record appended, a set of files renamed). Once the process is ending,
/// a step no longer starts: this thread waits for the end instead.
pub fn whole<T>(step: impl FnOnce() -> T) -> T {
    EXITS.step(step)
}

/// For the thread that handles SIGINT and SIGTERM: waits until no [`whole`] step is under way,
/// then, unless the outputs are published or the run is returning its own exit code (`None`:
/// the run ends by itself), removes every staged temporary file and marks the process as ending,
/// so that nothing more is staged or published. The caller then ends the process.
pub fn end_now() -> Option<Ending> {
    EXITS.end()
}

/// For the end of `main`: the run returns its own exit code, and a signal no longer ends it; if
/// one is ending the process already, this thread waits for that instead.
pub fn settle() {
    EXITS.settle()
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
        let trajectory = Trajectory {
            steps: 1,
            dt: 0.25,
            z: vec![0.0, 0.0, 0.0, 0.0, 1.5, -3.0, 0.046875, -0.09375, 0.375, -0.75],
            intervals: Vec::new(),
        };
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
    fn a_staged_file_is_registered_until_it_is_renamed_or_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let staged = |path: &Path| EXITS.lock().staged.iter().any(|(_, p)| p == path);
        let pending = PendingOutput::prepare("the trajectory", &Destination::File(dir.path().join("a.csv"))).unwrap();
        let PendingOutput::File { temp, .. } = &pending else { panic!("a file output") };
        let path = temp.temp.as_ref().unwrap().path().to_path_buf();
        assert!(staged(&path), "the temporary file is not registered");
        drop(pending);
        assert!(!staged(&path) && !path.exists(), "dropped: still registered or still there");
        let pending = PendingOutput::prepare("the trajectory", &Destination::File(dir.path().join("b.csv"))).unwrap();
        let PendingOutput::File { temp, .. } = &pending else { panic!("a file output") };
        let path = temp.temp.as_ref().unwrap().path().to_path_buf();
        pending.commit(|w| w.write_all(b"new")).unwrap();
        assert!(!staged(&path), "renamed: still registered");
    }

    #[test]
    fn the_end_removes_the_staged_files_after_the_step_under_way_and_then_nothing_starts() {
        let exits = Exits::new();
        let dir = tempfile::tempdir().unwrap();
        let staged = dir.path().join(".out.csv.x.tmp");
        std::fs::write(&staged, "half").unwrap();
        Exits::register(&mut exits.lock(), staged.clone());
        let step_done = AtomicBool::new(false);
        let ending = std::thread::scope(|scope| {
            scope.spawn(|| {
                exits.step(|| {
                    // The end waits for this step: it is still waiting when the step ends.
                    while !exits.waiting.load(Ordering::SeqCst) {
                        std::thread::yield_now();
                    }
                    std::thread::sleep(std::time::Duration::from_millis(20));
                    step_done.store(true, Ordering::SeqCst);
                })
            });
            while exits.lock().busy == 0 {
                std::thread::yield_now();
            }
            let ending = exits.end();
            assert!(step_done.load(Ordering::SeqCst), "the end did not wait for the step");
            ending
        });
        assert!(ending.is_some_and(|e| e.stream.is_none()));
        assert!(!staged.exists(), "the staged file was not removed");
        assert_eq!(exits.lock().phase, Phase::Ending);
    }

    #[test]
    fn once_published_or_settled_a_signal_no_longer_ends_the_run() {
        let published = Exits::new();
        published.streaming("the trajectory");
        published.published();
        assert!(published.end().is_none());
        let settled = Exits::new();
        settled.settle();
        assert!(settled.end().is_none());
        let streaming = Exits::new();
        streaming.streaming("the trajectory");
        assert_eq!(streaming.end().and_then(|e| e.stream), Some("the trajectory"));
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
