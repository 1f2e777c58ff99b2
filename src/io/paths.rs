//! File identity for the command line's files: which paths name the same file (device and inode,
//! through symbolic links), which name one of plan's own open descriptors (`/dev/stdout`,
//! `/dev/fd/3`, a file the shell redirected to), whether this user may replace an existing file,
//! and the check that no output overwrites an input, another output or a shared stream; and
//! where an output goes (`Destination`: a file, standard output, or another own descriptor).

use std::ffi::CString;
use std::io;
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU8, Ordering};

/// Bit n set: descriptor n (0, 1 or 2) was closed when the process started.
static CLOSED_AT_START: AtomicU8 = AtomicU8::new(0);

/// Records which of descriptors 0, 1 and 2 are closed. The binary calls this from a constructor
/// (`.init_array`), before Rust's start-up code reopens closed standard descriptors on
/// /dev/null, after which `plan >&-` would look like `plan >/dev/null`.
pub fn record_closed_standard_fds() {
    let mut mask = 0;
    for fd in 0..3 {
        if !crate::io::os::fd_is_open(fd) {
            mask |= 1 << fd;
        }
    }
    CLOSED_AT_START.store(mask, Ordering::SeqCst);
}

/// Whether standard descriptor `fd` was closed when plan started (see
/// [`record_closed_standard_fds`]).
pub(crate) fn closed_at_start(fd: i32) -> bool {
    (0..3).contains(&fd) && CLOSED_AT_START.load(Ordering::SeqCst) & (1 << fd) != 0
}

/// What a path or descriptor names, for "same file" checks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum FileKey {
    /// An existing regular file.
    Inode { dev: u64, ino: u64 },
    /// A file that does not exist yet: the absolute path with its directory resolved.
    Path(PathBuf),
}

/// The identity of the file `path` names, through symbolic links; `None` for an existing file
/// that is not a regular file (a device or FIFO is written in place, so nothing is destroyed).
pub(crate) fn file_key(path: &Path) -> Option<FileKey> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Some(FileKey::Inode { dev: m.dev(), ino: m.ino() }),
        Ok(_) => None,
        Err(_) => Some(FileKey::Path(link_target(path).unwrap_or_else(|_| resolved(path)))),
    }
}

/// Where writing to the path `path` that does not exist (or is a dangling symbolic link) creates
/// the file: its symbolic links followed hop by hop (a relative target is relative to the link's
/// directory) to the first name that is not a link, with its directory resolved. As open(2) with
/// `O_CREAT` does, so `ln -s o.csv l.json` makes `l.json` and `o.csv` the same new file. More than
/// 40 hops (a loop) is `ELOOP`, as for open(2).
pub(crate) fn link_target(path: &Path) -> io::Result<PathBuf> {
    let mut p = resolved(path);
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)?;
                p = resolved(&parent_or_dot(&p).join(target));
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::from_raw_os_error(libc::ELOOP))
}

fn parent_or_dot(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The absolute path with its directory canonicalised (the file itself need not exist).
fn resolved(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    match (absolute.parent().and_then(|d| std::fs::canonicalize(d).ok()), absolute.file_name()) {
        (Some(dir), Some(name)) => dir.join(name),
        _ => absolute,
    }
}

/// The identity of the regular file open on descriptor `fd`, if it is one.
pub(crate) fn fd_key(fd: i32) -> Option<FileKey> {
    crate::io::os::fd_regular_file(fd).map(|(dev, ino)| FileKey::Inode { dev, ino })
}

/// Whether descriptor `fd` is open for writing; the error says why not.
pub fn fd_writable(fd: i32) -> io::Result<()> {
    if closed_at_start(fd) {
        return Err(io::Error::new(
            io::ErrorKind::NotConnected,
            "it is closed (plan was started with it closed, e.g. `>&-`); redirect it or name a file",
        ));
    }
    match crate::io::os::fd_access(fd)? {
        crate::io::os::Access::Writable => Ok(()),
        crate::io::os::Access::ReadOnly => {
            Err(io::Error::new(io::ErrorKind::PermissionDenied, "it is open for reading only"))
        }
    }
}

/// The descriptor of plan's own that writing to `path` would reach, if any: `/dev/stdout`,
/// `/dev/stderr`, `/dev/fd/N`, `/proc/self/fd/N` (directly or through symbolic links), or a
/// regular file that one of plan's descriptors open for writing already refers to
/// (`plan --out log >>log`). Such an output is a stream: written through the descriptor, never
/// replaced by a rename (which would swap a new file in under the shell's redirection).
pub(crate) fn own_descriptor(path: &Path) -> Option<i32> {
    proc_fd_link(path).or_else(|| open_writer_of(path))
}

/// `N` when `path` resolves, hop by hop, to an entry of this process's `/proc/<pid>/fd`.
fn proc_fd_link(path: &Path) -> Option<i32> {
    let mut p = std::path::absolute(path).ok()?;
    for _ in 0..40 {
        let (dir, name) = (p.parent()?, p.file_name()?);
        if std::fs::canonicalize(dir).is_ok_and(|d| is_own_fd_dir(&d)) {
            return name.to_str()?.parse().ok();
        }
        let target = std::fs::read_link(&p).ok()?;
        p = dir.join(target);
    }
    None
}

/// `/proc/<our pid>/fd` or `/proc/<our pid>/task/<tid>/fd` (what `/proc/self/fd`, `/dev/fd` and
/// `/proc/thread-self/fd` canonicalise to).
fn is_own_fd_dir(dir: &Path) -> bool {
    let pid = std::process::id().to_string();
    let parts: Vec<&std::ffi::OsStr> = dir.iter().collect();
    match parts.as_slice() {
        [root, proc, p, fd] => *root == "/" && *proc == "proc" && *p == pid.as_str() && *fd == "fd",
        [root, proc, p, task, _, fd] => {
            *root == "/" && *proc == "proc" && *p == pid.as_str() && *task == "task" && *fd == "fd"
        }
        _ => false,
    }
}

/// The lowest descriptor open for writing on the regular file `path` names.
fn open_writer_of(path: &Path) -> Option<i32> {
    let key @ Some(FileKey::Inode { .. }) = file_key(path) else { return None };
    open_descriptors().into_iter().find(|&fd| fd_key(fd) == key && fd_writable(fd).is_ok())
}

/// This process's open descriptors, ascending (0, 1, 2 where /proc is not mounted).
fn open_descriptors() -> Vec<i32> {
    let mut fds: Vec<i32> = match std::fs::read_dir("/proc/self/fd") {
        Ok(entries) => entries.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok()).collect(),
        Err(_) => vec![0, 1, 2],
    };
    fds.sort_unstable();
    fds
}

/// Whether this process may replace the existing regular file `target`: it needs write
/// permission on the file, by access(2) with the effective ids, so root may replace a
/// mode-444 file as `cp` may; and in a sticky directory (`/tmp`) the file or the directory must
/// be its own, or the rename is refused. The error says which, and the advice that fits it:
/// `chmod u+w` helps a read-only file, but not a sticky directory, where only the file's owner,
/// the directory's owner or root may replace the file whatever its mode.
pub(crate) fn may_replace(target: &Path) -> Result<(), String> {
    let c_path = CString::new(target.as_os_str().as_bytes()).map_err(|e| e.to_string())?;
    let euid = crate::io::os::effective_uid();
    if let Err(e) = crate::io::os::may_write(&c_path) {
        // chmod is for the file's owner: another user's file needs another path (or its owner).
        let owner = std::fs::metadata(target).map(|m| m.uid()).ok();
        let advice = match owner {
            Some(uid) if uid != euid => format!(
                "it belongs to another user (uid {uid}), so only they can make it writable; choose another path"
            ),
            _ => "make it writable (chmod u+w) or choose another path".to_string(),
        };
        return Err(format!("the file is read-only for this user ({e}); {advice}"));
    }
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let (Ok(file), Ok(dir_meta)) = (std::fs::metadata(target), std::fs::metadata(dir))
        && euid != 0
        && dir_meta.mode() & libc::S_ISVTX != 0
        && file.uid() != euid
        && dir_meta.uid() != euid
    {
        return Err(format!(
            "it belongs to another user (uid {}) in a sticky directory ({}), which forbids replacing it \
             whatever its mode (chmod would not help); choose another path, or have its owner remove it",
            file.uid(),
            dir.display()
        ));
    }
    Ok(())
}

/// Two files of the command line that must not be the same.
#[derive(Debug, thiserror::Error)]
pub enum ClashError {
    #[error("{output} and {input} name the same file: the output would destroy the input; choose another output path")]
    OverwritesInput { output: String, input: String },
    #[error("{first} and {second} name the same file {path}; give each output its own file")]
    SameOutput { first: String, second: String, path: String },
    /// `advice`: "give --out FILE" only when the trajectory is one of them through `--out -` (or
    /// no `--out`); when `--out` already names a file, "give each of them its own file".
    #[error("{users} would all write to standard output{advice}")]
    SharedStdout { users: String, advice: &'static str },
    #[error("{users} would all read standard input; only one of them can: give the others a file")]
    SharedStdin { users: String },
    #[error("{users} would all write to file descriptor {fd}; give each output its own file")]
    SharedDescriptor { users: String, fd: i32 },
}

struct Entry<'a> {
    flag: &'a str,
    arg: &'a Path,
    key: Option<FileKey>,
    /// The descriptor an output is written through (`-`, `/dev/stdout`, …).
    fd: Option<i32>,
}

impl Entry<'_> {
    fn shown(&self) -> String {
        format!("{} {}", self.flag, self.arg.display())
    }
}

/// Refuses two inputs that both read standard input (`-`: `--config -` with `--compare -`),
/// before any of them is read.
pub fn one_stdin_reader(inputs: &[(&str, Option<&Path>)]) -> Result<(), ClashError> {
    let users: Vec<String> = inputs
        .iter()
        .filter_map(|&(flag, arg)| arg.filter(|a| a.as_os_str() == "-").map(|a| format!("{flag} {}", a.display())))
        .collect();
    if users.len() > 1 {
        return Err(ClashError::SharedStdin { users: users.join(" and ") });
    }
    Ok(())
}

/// Refuses, before any work, an output that is the same file as an input (`--config`,
/// `--compare`, `--init`, `initial_guess.from_csv`: `-` is standard input, compared by the file
/// it is redirected from) or as another output, and two outputs on one stream. Files are the
/// same when they share device and inode (through symbolic and hard links) or, where they do not
/// exist yet, the resolved path. Each entry is (flag, argument as given); `None` is an absent
/// flag, so a new file flag is one more line at the call site.
pub fn check_clashes(outputs: &[(&str, Option<&Path>)], inputs: &[(&str, Option<&Path>)]) -> Result<(), ClashError> {
    let outputs: Vec<Entry> = outputs
        .iter()
        .filter_map(|&(flag, arg)| {
            let arg = arg?;
            let fd = match Destination::parse(arg) {
                Destination::Stdout => Some(1),
                Destination::Descriptor { fd, .. } => Some(fd),
                Destination::File(_) => None,
            };
            let key = match fd {
                Some(fd) => fd_key(fd),
                None => file_key(arg),
            };
            Some(Entry { flag, arg, key, fd })
        })
        .collect();
    let inputs: Vec<Entry> = inputs
        .iter()
        .filter_map(|&(flag, arg)| {
            let arg = arg?;
            let key = if arg.as_os_str() == "-" { fd_key(0) } else { file_key(arg) };
            Some(Entry { flag, arg, key, fd: None })
        })
        .collect();

    for (i, o) in outputs.iter().enumerate() {
        let Some(fd) = o.fd else { continue };
        let sharing: Vec<String> = outputs.iter().filter(|p| p.fd == Some(fd)).map(Entry::shown).collect();
        if sharing.len() > 1 && outputs[..i].iter().all(|p| p.fd != Some(fd)) {
            let users = sharing.join(" and ");
            return Err(if fd == 1 {
                let out_is_dash =
                    outputs.iter().any(|p| p.fd == Some(1) && p.flag == "--out" && p.arg.as_os_str() == "-");
                let advice = if out_is_dash {
                    " (no --out means --out -); give --out FILE"
                } else {
                    "; give each of them its own file"
                };
                ClashError::SharedStdout { users, advice }
            } else {
                ClashError::SharedDescriptor { users, fd }
            });
        }
    }
    for o in &outputs {
        if let Some(i) = inputs.iter().find(|i| o.key.is_some() && i.key == o.key) {
            return Err(ClashError::OverwritesInput { output: o.shown(), input: i.shown() });
        }
    }
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[i + 1..] {
            // Two streams on different descriptors of one file (`>log 2>&1`) append in turn.
            if a.key.is_some() && a.key == b.key && !(a.fd.is_some() && b.fd.is_some()) {
                return Err(ClashError::SameOutput {
                    first: a.shown(),
                    second: b.shown(),
                    path: b.arg.display().to_string(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hard_and_symbolic_links_are_the_same_file_and_new_paths_compare_resolved() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.csv");
        std::fs::write(&real, "x").unwrap();
        std::fs::hard_link(&real, dir.path().join("hard.csv")).unwrap();
        std::os::unix::fs::symlink(&real, dir.path().join("soft.csv")).unwrap();
        let key = file_key(&real);
        assert!(matches!(key, Some(FileKey::Inode { .. })));
        assert_eq!(file_key(&dir.path().join("hard.csv")), key);
        assert_eq!(file_key(&dir.path().join("soft.csv")), key);
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        assert_eq!(file_key(&dir.path().join("sub/../new.csv")), file_key(&dir.path().join("new.csv")));
        assert_ne!(file_key(&dir.path().join("new.csv")), file_key(&dir.path().join("other.csv")));
        assert_eq!(file_key(Path::new("/dev/null")), None, "a device is written in place");
    }

    #[test]
    fn a_link_to_a_file_not_yet_there_is_the_file_it_would_create() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::os::unix::fs::symlink("o.csv", d.join("sl.json")).unwrap();
        assert_eq!(file_key(&d.join("sl.json")), file_key(&d.join("o.csv")));
        // Two hops, the second through a relative target in another directory.
        std::fs::create_dir(d.join("sub")).unwrap();
        std::os::unix::fs::symlink("../o.csv", d.join("sub/up")).unwrap();
        std::os::unix::fs::symlink("sub/up", d.join("two")).unwrap();
        assert_eq!(file_key(&d.join("two")), file_key(&d.join("o.csv")));
        assert_eq!(link_target(&d.join("two")).unwrap(), std::fs::canonicalize(d).unwrap().join("o.csv"));
        assert_ne!(file_key(&d.join("sl.json")), file_key(&d.join("other.csv")));
        std::os::unix::fs::symlink("loop2", d.join("loop1")).unwrap();
        std::os::unix::fs::symlink("loop1", d.join("loop2")).unwrap();
        assert_eq!(link_target(&d.join("loop1")).unwrap_err().raw_os_error(), Some(libc::ELOOP));
    }

    #[test]
    fn proc_fd_spellings_name_our_descriptors() {
        for (path, fd) in [("/dev/stdout", 1), ("/dev/stderr", 2), ("/dev/fd/7", 7), ("/proc/self/fd/5", 5)] {
            assert_eq!(proc_fd_link(Path::new(path)), Some(fd), "{path}");
        }
        assert_eq!(proc_fd_link(Path::new("/dev/null")), None);
        if std::process::id() != 1 {
            assert_eq!(proc_fd_link(Path::new("/proc/1/fd/1")), None, "another process's descriptor");
        }
    }

    #[test]
    fn a_file_open_for_writing_on_a_descriptor_is_that_descriptor() {
        use std::os::fd::AsRawFd;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log");
        let file = std::fs::OpenOptions::new().create(true).append(true).open(&path).unwrap();
        assert_eq!(own_descriptor(&path), Some(file.as_raw_fd()));
        drop(file);
        let reader = std::fs::File::open(&path).unwrap();
        assert_eq!(own_descriptor(&path), None, "a descriptor open for reading only is not a stream");
        drop(reader);
    }
}

/// Where an output goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Destination {
    Stdout,
    File(PathBuf),
    /// One of plan's own open descriptors other than standard output, named by a path such as
    /// `/dev/stderr` or `/dev/fd/3` (see [`own_descriptor`]): written through the
    /// descriptor, never replaced.
    Descriptor {
        fd: i32,
        path: PathBuf,
    },
}

impl Destination {
    /// `-` means standard output, and so does any path that reaches plan's descriptor 1
    /// (`/dev/stdout`, or the file the shell redirected standard output to).
    pub fn parse(arg: &Path) -> Destination {
        if arg.as_os_str() == "-" {
            return Destination::Stdout;
        }
        match own_descriptor(arg) {
            Some(1) => Destination::Stdout,
            Some(fd) => Destination::Descriptor { fd, path: arg.to_path_buf() },
            None => Destination::File(arg.to_path_buf()),
        }
    }
}
