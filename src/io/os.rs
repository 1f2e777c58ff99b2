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

/// Ends the process at once with `code` after writing `message` to standard error (write(2) on
/// descriptor 2, not Rust's locked `stderr`, which a blocked thread may hold): `_exit(2)` runs no
/// destructors, no `atexit` handlers and flushes no buffers, so it is safe while another thread
/// is inside Ipopt (whose C++ and Fortran static destructors must not run under it). For the
/// signal thread, once every staged temporary file is removed.
pub fn exit_now(code: u8, message: &[u8]) -> ! {
    let mut rest = message;
    while !rest.is_empty() {
        // SAFETY: the pointer and length describe the live slice `rest`; write(2) only reads it.
        let written = unsafe { libc::write(2, rest.as_ptr().cast(), rest.len()) };
        if written <= 0 {
            break; // standard error is closed or full: the exit code still says it
        }
        rest = &rest[written as usize..];
    }
    // SAFETY: _exit has no preconditions; it ends every thread of the process at once.
    unsafe { libc::_exit(i32::from(code)) }
}

/// A descriptor that refers to process `pid` itself (pidfd_open(2)), not to its number: a
/// signal sent through it can never reach another process that reused the number, and it
/// becomes readable when the process ends (whether or not it has been waited for).
pub fn pidfd_open(pid: u32) -> io::Result<std::os::fd::OwnedFd> {
    use std::os::fd::FromRawFd;
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor (close-on-exec) or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0 as libc::c_uint) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: the descriptor was just created by pidfd_open and is owned by nobody else.
    Ok(unsafe { std::os::fd::OwnedFd::from_raw_fd(fd as i32) })
}

/// Sends `signal` to the process `pidfd` refers to (pidfd_send_signal(2)); a process that has
/// ended already is not an error.
pub fn pidfd_signal(pidfd: &std::os::fd::OwnedFd, signal: i32) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    // SAFETY: the descriptor is open for the lifetime of the borrow; a null siginfo asks the
    // kernel to fill it in as kill(2) would.
    let r = unsafe {
        libc::syscall(libc::SYS_pidfd_send_signal, pidfd.as_raw_fd(), signal, std::ptr::null::<libc::siginfo_t>(), 0)
    };
    if r != 0 {
        let e = io::Error::last_os_error();
        return if e.raw_os_error() == Some(libc::ESRCH) { Ok(()) } else { Err(e) };
    }
    Ok(())
}

/// Waits until every process of `pidfds` has ended or `timeout` has passed (poll(2) on each
/// pidfd); `true`: all have ended.
pub fn wait_ended(pidfds: &[std::os::fd::OwnedFd], timeout: std::time::Duration) -> bool {
    use std::os::fd::AsRawFd;
    let deadline = std::time::Instant::now() + timeout;
    for pidfd in pidfds {
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let mut entry = libc::pollfd { fd: pidfd.as_raw_fd(), events: libc::POLLIN, revents: 0 };
            // SAFETY: one pollfd we own, for the duration of the call.
            let r = unsafe { libc::poll(&mut entry, 1, left.as_millis().min(i32::MAX as u128) as i32) };
            if r > 0 {
                break;
            }
            if r == 0 || io::Error::last_os_error().kind() != io::ErrorKind::Interrupted {
                return false;
            }
        }
    }
    true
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
