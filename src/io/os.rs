//! The operating-system boundary: every libc call plan makes, each behind a safe function with
//! its `// SAFETY:` note. Besides `solver::ipopt` (Ipopt's C interface) this is the only module
//! allowed `unsafe` code (`[lints]` in Cargo.toml denies it elsewhere).
#![allow(unsafe_code)]

use std::ffi::CStr;
use std::fs::File;
use std::io;
use std::mem::ManuallyDrop;

/// Whether descriptor `fd` is open (fcntl `F_GETFD` succeeds).
pub(crate) fn fd_is_open(fd: i32) -> bool {
    // SAFETY: fcntl(F_GETFD) only queries the descriptor table; any integer is a valid argument.
    unsafe { libc::fcntl(fd, libc::F_GETFD) != -1 }
}

/// How descriptor `fd` may be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Access {
    ReadOnly,
    Writable,
}

/// The access mode descriptor `fd` was opened with (fcntl `F_GETFL`); `NotFound` when it is not
/// open.
pub(crate) fn fd_access(fd: i32) -> io::Result<Access> {
    // SAFETY: fcntl(F_GETFL) only queries the descriptor's status flags.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    if flags == -1 {
        let err = io::Error::last_os_error();
        if err.raw_os_error() == Some(libc::EBADF) {
            return Err(io::Error::new(io::ErrorKind::NotFound, "it is not open"));
        }
        return Err(err);
    }
    Ok(match flags & libc::O_ACCMODE {
        libc::O_WRONLY | libc::O_RDWR => Access::Writable,
        _ => Access::ReadOnly,
    })
}

/// Device and inode of the regular file open on descriptor `fd`; `None` when `fd` is not open
/// or not a regular file.
pub(crate) fn fd_regular_file(fd: i32) -> Option<(u64, u64)> {
    let mut st = std::mem::MaybeUninit::<libc::stat>::uninit();
    // SAFETY: fstat writes a `struct stat` into the buffer we own; on failure it writes nothing
    // and we do not read it.
    if unsafe { libc::fstat(fd, st.as_mut_ptr()) } != 0 {
        return None;
    }
    // SAFETY: fstat returned 0, so it filled the buffer.
    let st = unsafe { st.assume_init() };
    ((st.st_mode & libc::S_IFMT) == libc::S_IFREG).then_some((st.st_dev, st.st_ino))
}

/// access(2) with the effective ids (`faccessat(…, W_OK, AT_EACCESS)`): may this process write
/// the file `path`?
pub(crate) fn may_write(path: &CStr) -> io::Result<()> {
    // SAFETY: `path` is a valid NUL-terminated string; faccessat only reads it.
    if unsafe { libc::faccessat(libc::AT_FDCWD, path.as_ptr(), libc::W_OK, libc::AT_EACCESS) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Clears `O_NONBLOCK` on an open file (fcntl `F_GETFL`/`F_SETFL`), so that writes wait for
/// room instead of failing with `EAGAIN`: a FIFO opened with `O_NONBLOCK` (to learn whether a
/// reader is there without waiting for one) is then written like any other file.
pub(crate) fn set_blocking(file: &File) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    let fd = file.as_raw_fd();
    // SAFETY: fcntl(F_GETFL) only queries the status flags of a descriptor `file` owns.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    if flags == -1 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: fcntl(F_SETFL) only changes the status flags of a descriptor `file` owns.
    if unsafe { libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) } == -1 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// The effective user id.
pub fn effective_uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// Runs `write` on descriptor `fd` as a `File`, without taking ownership: the descriptor stays
/// open afterwards. The caller must have checked that `fd` is open (e.g. with [`fd_access`]).
pub(crate) fn with_descriptor<T>(fd: i32, write: impl FnOnce(&File) -> T) -> T {
    use std::os::fd::FromRawFd;
    // SAFETY: the caller checked that `fd` is open and nothing closes it while `write` runs;
    // ManuallyDrop keeps this borrowed descriptor open when the `File` goes out of scope.
    let file = ManuallyDrop::new(unsafe { File::from_raw_fd(fd) });
    write(&file)
}

/// Ends the process as a broken pipe ends Unix tools: restores SIGPIPE's default action (Rust
/// ignores it) and raises it. Returns only should the signal somehow not end the process.
pub fn die_by_sigpipe() -> u8 {
    // SAFETY: restoring SIGPIPE's default action and raising it has no memory-safety
    // preconditions; the default action ends the whole process.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        libc::raise(libc::SIGPIPE);
    }
    128 + libc::SIGPIPE as u8
}

/// Asks the kernel to SIGKILL this process when its parent dies (a sweep worker, whose
/// coordinator may be killed with SIGKILL), then checks that the parent is still `parent`
/// (it may have died before the request). `false`: it is gone.
pub fn die_with_parent(parent: u32) -> io::Result<bool> {
    // SAFETY: PR_SET_PDEATHSIG takes a signal number and has no memory-safety preconditions.
    if unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0) } != 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: getppid has no preconditions and cannot fail.
    Ok(unsafe { libc::getppid() } as u32 == parent)
}

/// Sends SIGTERM to process `pid` (a sweep worker this process started and has not reaped).
pub fn terminate(pid: u32) -> io::Result<()> {
    // SAFETY: kill(2) has no memory-safety preconditions; the pid is a child not yet waited for,
    // so it cannot have been reused.
    if unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// syncfs(2): writes every dirty page of the file system holding `file` to disk (a sweep's
/// thousands of trajectory files at once, before its results are published).
pub fn sync_file_system(file: &File) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    // SAFETY: the descriptor is open for the lifetime of the borrow.
    if unsafe { libc::syncfs(file.as_raw_fd()) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Takes an exclusive advisory lock (flock(2)) on an open file without waiting; `false` when
/// another process holds it. Released when the file is closed.
pub fn try_lock(file: &File) -> io::Result<bool> {
    use std::os::fd::AsRawFd;
    // SAFETY: the descriptor is open for the lifetime of the borrow.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
        return Ok(true);
    }
    let e = io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) { Ok(false) } else { Err(e) }
}

/// A pipe (read end, write end) for tests of stream outputs.
#[cfg(test)]
pub fn pipe() -> (File, File) {
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: pipe writes two descriptors into the array we own.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0, "pipe(2) failed");
    // SAFETY: both descriptors were just created by pipe(2) and are owned by nobody else.
    unsafe { (File::from_raw_fd(fds[0]), File::from_raw_fd(fds[1])) }
}
