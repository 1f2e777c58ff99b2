//! Output: the trajectory CSV, the JSON summary, and atomic file replacement.
//!
//! Writers take `impl Write` so their bytes are unit-testable; files are written to a temporary
//! file in the target directory and renamed over the target only when complete.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::trajectory::Trajectory;

/// The CSV header, fixed by the interface.
pub const CSV_HEADER: [&str; 8] = ["k", "t", "px", "py", "vx", "vy", "ax", "ay"];

/// One CSV row as numbers; `None` is an empty field (the last row's controls).
pub type Row = [Option<f64>; 8];

/// One CSV row: index k, time t, state x and the control in force (`None` on the last row).
pub fn row(k: usize, t: f64, x: [f64; 4], u: Option<[f64; 2]>) -> Row {
    [Some(k as f64), Some(t), Some(x[0]), Some(x[1]), Some(x[2]), Some(x[3]), u.map(|u| u[0]), u.map(|u| u[1])]
}

/// The trajectory as CSV rows: row k holds x_k and the control applied on [t_k, t_{k+1}).
pub fn csv_rows(trajectory: &Trajectory) -> Vec<Row> {
    let z = trajectory.stages();
    (0..=trajectory.steps)
        .map(|k| row(k, trajectory.time(k), z.state(k), (k < trajectory.steps).then(|| z.control(k))))
        .collect()
}

/// Shortest text that parses back to the same f64 (Rust's `{:?}`), e.g. `0.25`, `-3.0`, `4.1e-32`.
pub fn format_float(x: f64) -> String {
    format!("{x:?}")
}

/// Writes the trajectory CSV. Deterministic: the same trajectory always gives the same bytes.
pub fn write_csv(out: impl Write, trajectory: &Trajectory) -> io::Result<()> {
    write_rows_csv(out, &csv_rows(trajectory))
}

/// Writes rows in the trajectory CSV format: the header `k,t,px,py,vx,vy,ax,ay`, `k` as an
/// integer, floats in their shortest round-trip form, empty fields for `None`.
pub fn write_rows_csv(out: impl Write, rows: &[Row]) -> io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(CSV_HEADER)?;
    let mut fields: Vec<String> = Vec::with_capacity(8);
    for (k, row) in rows.iter().enumerate() {
        fields.clear();
        fields.push(k.to_string());
        fields.extend(row[1..].iter().map(|v| v.map_or_else(String::new, format_float)));
        w.write_record(&fields)?;
    }
    w.flush()?;
    Ok(())
}

/// Reads at most `limit` bytes of a file; `None` when it holds more (it is not read further).
pub fn read_bounded(path: &Path, limit: u64) -> io::Result<Option<Vec<u8>>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    File::open(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    Ok((bytes.len() as u64 <= limit).then_some(bytes))
}

/// Writes any serialisable value as pretty JSON with a trailing newline.
pub fn write_json(mut out: impl Write, value: &impl Serialize) -> io::Result<()> {
    serde_json::to_writer_pretty(&mut out, value)?;
    out.write_all(b"\n")?;
    out.flush()
}

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {what} to {path}: directory {dir} does not exist; create it or choose another path")]
    MissingDirectory { what: &'static str, path: PathBuf, dir: PathBuf },
    #[error("cannot write {what} to {path}: {source}")]
    Create { what: &'static str, path: PathBuf, source: io::Error },
    #[error("cannot write {what} to {path}: {source}; the previous file (if any) is unchanged")]
    Write { what: &'static str, path: PathBuf, source: io::Error },
    #[error("cannot write {what} to standard output: {source}")]
    Stdout { what: &'static str, source: io::Error },
    #[error("cannot write {what} to {path}: {source}")]
    Device { what: &'static str, path: PathBuf, source: io::Error },
}

/// Where an output goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Destination {
    Stdout,
    File(PathBuf),
}

impl Destination {
    /// `-` means standard output.
    pub fn parse(arg: &Path) -> Destination {
        if arg.as_os_str() == "-" { Destination::Stdout } else { Destination::File(arg.to_path_buf()) }
    }
}

/// An output whose temporary file already exists in the target directory, so that an unwritable
/// destination is reported before any solving. Dropping it without `commit` removes the
/// temporary file and leaves the target untouched.
///
/// Targets that exist but are not regular files (`/dev/null`, a FIFO, a terminal) are opened
/// and written directly at commit: renaming a temporary file over them would replace the device
/// node itself.
#[derive(Debug)]
pub enum PendingOutput {
    Stdout { what: &'static str },
    File { what: &'static str, target: PathBuf, temp: tempfile::NamedTempFile },
    Special { what: &'static str, target: PathBuf },
}

impl PendingOutput {
    pub fn prepare(what: &'static str, destination: &Destination) -> Result<PendingOutput, OutputError> {
        let mut target = match destination {
            Destination::Stdout => return Ok(PendingOutput::Stdout { what }),
            Destination::File(path) => path.clone(),
        };
        if let Ok(meta) = std::fs::metadata(&target) {
            if !meta.is_file() && !meta.is_dir() {
                // Fail now, not after solving, when the device cannot be opened for writing.
                std::fs::OpenOptions::new()
                    .write(true)
                    .open(&target)
                    .map_err(|source| OutputError::Create { what, path: target.clone(), source })?;
                return Ok(PendingOutput::Special { what, target });
            }
            // Through a symbolic link: replace the file it points to, not the link.
            if std::fs::symlink_metadata(&target).is_ok_and(|m| m.file_type().is_symlink()) {
                target = std::fs::canonicalize(&target)
                    .map_err(|source| OutputError::Create { what, path: target.clone(), source })?;
            }
        }
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(OutputError::MissingDirectory { what, path: target, dir });
        }
        if target.is_dir() {
            let source = io::Error::new(io::ErrorKind::IsADirectory, "it is a directory");
            return Err(OutputError::Create { what, path: target, source });
        }
        let file_name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let temp = tempfile::Builder::new()
            .prefix(&format!(".{file_name}."))
            .suffix(".tmp")
            .tempfile_in(&dir)
            .map_err(|source| OutputError::Create { what, path: target.clone(), source })?;
        Ok(PendingOutput::File { what, target, temp })
    }

    /// Writes the content to the temporary file (streams are deferred to `publish`), without
    /// touching the target yet. Stage every output first, then publish them together, so a
    /// failure in one (a full disk) leaves every target as it was.
    pub fn stage<'a>(
        self,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()> + 'a,
    ) -> Result<StagedOutput<'a>, OutputError> {
        match self {
            PendingOutput::Stdout { what } => Ok(StagedOutput::Stream { what, device: None, write: Box::new(write) }),
            PendingOutput::Special { what, target } => {
                Ok(StagedOutput::Stream { what, device: Some(target), write: Box::new(write) })
            }
            PendingOutput::File { what, target, temp } => {
                let fail = |source| OutputError::Write { what, path: target.clone(), source };
                {
                    let mut w = BufWriter::new(temp.as_file());
                    write(&mut w).map_err(fail)?;
                    w.flush().map_err(fail)?;
                }
                set_permissions(temp.as_file(), &target).map_err(fail)?;
                Ok(StagedOutput::File { what, target, temp })
            }
        }
    }

    /// Stages and publishes one output.
    pub fn commit(self, write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), OutputError> {
        publish(vec![self.stage(write)?])
    }
}

/// An output whose content is complete in its temporary file (or, for standard output and
/// devices, ready to be written), but not yet visible at the target.
/// Writes one output's content; deferred for streams until `publish`.
pub type ContentWriter<'a> = Box<dyn FnOnce(&mut dyn Write) -> io::Result<()> + 'a>;

pub enum StagedOutput<'a> {
    Stream {
        what: &'static str,
        /// `None`: standard output.
        device: Option<PathBuf>,
        write: ContentWriter<'a>,
    },
    File { what: &'static str, target: PathBuf, temp: tempfile::NamedTempFile },
}

/// Makes staged outputs visible: streams first (the only writes that can still fail for want of
/// space), then the renames. Temporary files of outputs not reached are removed on drop.
pub fn publish(staged: Vec<StagedOutput<'_>>) -> Result<(), OutputError> {
    let (streams, files): (Vec<_>, Vec<_>) = staged.into_iter().partition(|s| matches!(s, StagedOutput::Stream { .. }));
    for stream in streams {
        let StagedOutput::Stream { what, device, write } = stream else { unreachable!("partitioned") };
        match device {
            None => {
                let stdout = io::stdout();
                let mut lock = stdout.lock();
                write(&mut lock).and_then(|()| lock.flush()).map_err(|source| OutputError::Stdout { what, source })?;
            }
            Some(path) => {
                let fail = |source| OutputError::Device { what, path: path.clone(), source };
                let file = std::fs::OpenOptions::new().write(true).open(&path).map_err(fail)?;
                let mut w = BufWriter::new(file);
                write(&mut w).map_err(fail)?;
                w.flush().map_err(fail)?;
            }
        }
    }
    for file in files {
        let StagedOutput::File { what, target, temp } = file else { unreachable!("partitioned") };
        temp.persist(&target).map_err(|e| OutputError::Write { what, path: target.clone(), source: e.error })?;
    }
    Ok(())
}

/// A new output gets rw-r--r--; a replaced one keeps its mode (tempfile creates 0600).
fn set_permissions(file: &File, target: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(target).map(|m| m.permissions().mode()).unwrap_or(0o644);
        file.set_permissions(std::fs::Permissions::from_mode(mode & 0o7777))?;
    }
    Ok(())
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
        PendingOutput::prepare("the trajectory", &Destination::File(link.clone())).unwrap().commit(|w| w.write_all(b"new")).unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
    }

    #[test]
    fn missing_directory_is_reported() {
        let err = PendingOutput::prepare("the trajectory", &Destination::File("/nonexistent/dir/x.csv".into()))
            .unwrap_err();
        assert!(matches!(err, OutputError::MissingDirectory { .. }), "{err}");
    }
}
