//! Opening the files a load reads (SPEC §9): data files only, and, under
//! [`confine_files`](crate::Limits::confine_files), only files beneath the demo set's
//! folder.
//!
//! What a data file is, is decided by the open file, not by its name:
//!
//! - its type: a regular file, not a folder, a FIFO, a device or a socket;
//! - its file system: not one of the kernel's interface file systems (proc, sysfs,
//!   cgroup, cgroup2, debugfs, tracefs, securityfs, configfs, …; [`INTERFACE_FILE_SYSTEMS`]),
//!   refused before a byte is read, as reading some of their files has effects;
//! - its content: reading it gives exactly the bytes its size says. A pseudo file's size
//!   is not its content (0 for `/proc` and cgroup files, 4096 for sysfs ones), whatever
//!   file system serves it: a byte past the size is refused when it is read, an end
//!   before the size when it is reached. A file that grows or shrinks while it is read
//!   is refused the same way.
//!
//! Confined, the folder is opened once and every file is opened relative to it by the
//! kernel (`openat2` with `RESOLVE_BENEATH | RESOLVE_NO_SYMLINKS`, or, where that is
//! missing, one component at a time with `O_NOFOLLOW`), so that no folder swapped for a
//! symbolic link between a check and the open can lead outside: what is checked is what
//! is read. The rule: a relative path, through real folders (no symbolic link anywhere
//! beneath the folder, even one that points inside), whose `..` never climbs above the
//! folder.

use crate::error::{quoted_path, Error, ErrorKind, Result};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// A data file open for reading. Reads stop one byte past the size the file had when it
/// was opened; a read past it, or an end before it, fails and is kept as the reason
/// (what a load reports then).
#[derive(Debug)]
pub struct DataFile {
    file: File,
    origin: String,
    size: u64,
    read: u64,
    fault: Option<Fault>,
}

/// Why a [`DataFile`] stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fault {
    /// It gave more bytes than its size.
    Longer,
    /// It ended before its size.
    Shorter,
}

impl DataFile {
    /// Opens `path` (symbolic links followed), refusing what is not a data file and a
    /// file larger than `max_bytes`. The kind is checked on the path first, so that a
    /// FIFO or a device is not even opened; then on the open file, which is what counts.
    pub(crate) fn open(path: &Path, max_bytes: u64) -> Result<DataFile> {
        let metadata = std::fs::metadata(path).map_err(|e| cannot_read(path, &e))?;
        refuse_special(path, &metadata)?;
        let file = open_nonblocking(path).map_err(|e| cannot_read(path, &e))?;
        DataFile::checked(file, path, max_bytes)
    }

    /// `file` as a data file, after checking what it is.
    fn checked(file: File, path: &Path, max_bytes: u64) -> Result<DataFile> {
        DataFile::checked_as(file, path, max_bytes, true)
    }

    /// [`DataFile::checked`]; `by_file_system`: refuse the interface file systems before
    /// reading (off, the size rule alone is left: the tests of that rule).
    fn checked_as(
        file: File,
        path: &Path,
        max_bytes: u64,
        by_file_system: bool,
    ) -> Result<DataFile> {
        let metadata = file.metadata().map_err(|e| cannot_read(path, &e))?;
        refuse_special(path, &metadata)?;
        if by_file_system {
            refuse_interface_file(path, &file)?;
        }
        let size = metadata.len();
        if size > max_bytes {
            return Err(Error::parse(format!(
                "{}: the file is {size} bytes, larger than the limit max_file_bytes = {max_bytes} bytes",
                quoted_path(path)
            )));
        }
        Ok(DataFile {
            file,
            origin: quoted_path(path),
            size,
            read: 0,
            fault: None,
        })
    }

    /// The file's path as messages name it.
    pub(crate) fn origin(&self) -> &str {
        &self.origin
    }

    /// Why reading stopped, when the file is not what its size says.
    pub(crate) fn fault(&self) -> Option<Error> {
        let what = "it is not a plain data file (a file of the kernel's or another pseudo \
                    file system, whose size is not its content) or it changed while it was read";
        self.fault.map(|fault| {
            let message = match fault {
                Fault::Longer => format!(
                    "{}: cannot read: the file gives more bytes than its size ({} bytes): {what}",
                    self.origin, self.size
                ),
                Fault::Shorter => format!(
                    "{}: cannot read: the file ended after {} of its {} bytes: {what}",
                    self.origin, self.read, self.size
                ),
            };
            Error::new(ErrorKind::Io, message)
        })
    }

    /// After a parser stopped before the end: one more read, which finds a file that
    /// ends before its size (then [`DataFile::fault`] says so).
    pub(crate) fn check_end(&mut self) {
        if self.fault.is_none() && self.read < self.size {
            let mut buf = [0u8; 64];
            let _ = self.read(&mut buf);
        }
    }
}

impl Read for DataFile {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.fault.is_some() {
            return Err(std::io::Error::other("the file is not what its size says"));
        }
        // One byte past the size at most: enough to see a file longer than it says.
        let room = (self.size - self.read).saturating_add(1);
        let want = buf.len().min(usize::try_from(room).unwrap_or(usize::MAX));
        let n = self.file.read(&mut buf[..want])?;
        self.read += n as u64;
        let fault = match n {
            0 if self.read < self.size => Some(Fault::Shorter),
            _ if self.read > self.size => Some(Fault::Longer),
            _ => None,
        };
        if let Some(fault) = fault {
            self.fault = Some(fault);
            return Err(std::io::Error::other("the file is not what its size says"));
        }
        Ok(n)
    }
}

/// The kernel's interface file systems (`statfs` magic numbers of `linux/magic.h`), whose
/// files are views of kernel state, not stored data: their files are refused before a
/// byte is read.
pub const INTERFACE_FILE_SYSTEMS: [(u32, &str); 20] = [
    (0x0000_9fa0, "proc"),
    (0x6265_6572, "sysfs"),
    (0x0027_e0eb, "cgroup"),
    (0x6367_7270, "cgroup2"),
    (0x6462_6720, "debugfs"),
    (0x7472_6163, "tracefs"),
    (0x7363_6673, "securityfs"),
    (0x6265_6570, "configfs"),
    (0xcafe_4a11, "bpf"),
    (0x6165_676c, "pstore"),
    (0xde5e_81e4, "efivarfs"),
    (0xf97c_ff8c, "selinuxfs"),
    (0x4341_5d53, "smackfs"),
    (0x4249_4e4d, "binfmt_misc"),
    (0x6573_5543, "fusectl"),
    (0x0000_1cd1, "devpts"),
    (0x1980_0202, "mqueue"),
    (0x6e73_6673, "nsfs"),
    (0x6759_6969, "rpc_pipefs"),
    (0x6c6f_6f70, "binderfs"),
];

/// Refuses a file of one of the [`INTERFACE_FILE_SYSTEMS`].
#[cfg(target_os = "linux")]
fn refuse_interface_file(path: &Path, file: &File) -> Result<()> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: fstatfs writes into the zeroed struct it is given, for an open descriptor.
    let mut info: libc::statfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::fstatfs(file.as_raw_fd(), &mut info) } != 0 {
        return Ok(()); // no answer: the size rule still holds
    }
    #[allow(clippy::unnecessary_cast)] // f_type's type differs between targets
    let magic = (info.f_type as u64 & 0xffff_ffff) as u32;
    match INTERFACE_FILE_SYSTEMS.iter().find(|(m, _)| *m == magic) {
        Some((_, name)) => Err(io_error(
            path,
            format_args!(
                "it is a file of the kernel's {name} file system (a view of kernel state, \
                 not a data file)"
            ),
        )),
        None => Ok(()),
    }
}

#[cfg(not(target_os = "linux"))]
fn refuse_interface_file(_path: &Path, _file: &File) -> Result<()> {
    Ok(())
}

fn io_error(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::new(
        ErrorKind::Io,
        format!("{}: cannot read: {what}", quoted_path(path)),
    )
}

fn cannot_read(path: &Path, e: &std::io::Error) -> Error {
    io_error(path, e)
}

/// Refuses everything but a regular file, naming what it is.
fn refuse_special(path: &Path, metadata: &std::fs::Metadata) -> Result<()> {
    let kind = metadata.file_type();
    if kind.is_file() {
        return Ok(());
    }
    if kind.is_dir() {
        return Err(io_error(path, "it is a directory"));
    }
    #[cfg(unix)]
    let what = {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            "a FIFO (named pipe)"
        } else if kind.is_char_device() {
            "a character device"
        } else if kind.is_block_device() {
            "a block device"
        } else if kind.is_socket() {
            "a socket"
        } else if kind.is_symlink() {
            "a symbolic link"
        } else {
            "not a regular file"
        }
    };
    #[cfg(not(unix))]
    let what = "not a regular file";
    Err(io_error(
        path,
        format_args!("it is {what}, not a regular file; only regular files are read"),
    ))
}

/// Opens `path` for reading without waiting for a writer (a FIFO swapped in after the
/// check would otherwise block `open`, and a read of a kernel file that waits for
/// events fails instead of waiting).
fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    options.open(path)
}

// ------------------------------------------------------------------- confinement

/// The folder a confined load reads beneath, held open: the demo set and every file it
/// names are opened relative to this one descriptor.
#[derive(Debug)]
pub(crate) struct Folder {
    #[cfg(unix)]
    fd: std::os::fd::OwnedFd,
    path: PathBuf,
}

/// Why a path beneath the folder was refused.
#[derive(Debug, PartialEq, Eq)]
enum Refusal {
    /// An absolute path.
    Absolute,
    /// A `..` above the folder.
    Outside,
    /// A symbolic link in the path.
    Link,
    /// A NUL character in the path.
    Nul,
    /// The file system's own error.
    Os(i32),
    /// The folder itself or `..` as the last component.
    Folder,
    /// Another file between the check and the open.
    Changed,
}

impl Folder {
    /// Opens the folder `dir` (the empty path is the current folder).
    pub(crate) fn open(dir: &Path) -> Result<Folder> {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            let file = std::fs::OpenOptions::new()
                .read(true)
                .custom_flags(libc::O_DIRECTORY | libc::O_CLOEXEC)
                .open(dir)
                .map_err(|e| cannot_read(dir, &e))?;
            Ok(Folder {
                fd: file.into(),
                path: dir.to_path_buf(),
            })
        }
        #[cfg(not(unix))]
        {
            std::fs::read_dir(dir).map_err(|e| cannot_read(dir, &e))?;
            Ok(Folder {
                path: dir.to_path_buf(),
            })
        }
    }

    /// Opens the file named `name` in the folder, following a symbolic link there: the
    /// demo-set file, which the caller named.
    pub(crate) fn open_own(&self, name: &std::ffi::OsStr, max_bytes: u64) -> Result<DataFile> {
        let path = self.path.join(name);
        #[cfg(unix)]
        {
            use std::os::fd::{AsRawFd, FromRawFd};
            use std::os::unix::ffi::OsStrExt;
            let c_name = std::ffi::CString::new(name.as_bytes())
                .map_err(|_| io_error(&path, "the path contains a NUL character"))?;
            // SAFETY: openat with a valid descriptor and a NUL-terminated name.
            let fd = unsafe { libc::openat(self.fd.as_raw_fd(), c_name.as_ptr(), READ_FLAGS) };
            if fd < 0 {
                return Err(cannot_read(&path, &std::io::Error::last_os_error()));
            }
            // SAFETY: fd was just opened and is owned by nothing else.
            let file = unsafe { File::from_raw_fd(fd) };
            DataFile::checked(file, &path, max_bytes)
        }
        #[cfg(not(unix))]
        {
            DataFile::open(&path, max_bytes)
        }
    }

    /// Opens `entry` (a `file` entry of the demo set) beneath the folder: relative,
    /// through real folders, never above the folder ([`Folder`]); then as a data file.
    pub(crate) fn open_beneath(&self, entry: &str, max_bytes: u64) -> Result<DataFile> {
        let path = self.path.join(entry);
        let refused = |why: Refusal| {
            let reason = match why {
                Refusal::Absolute => format!(
                    "an absolute path; a confined file entry is a path relative to the demo \
                     set's folder {}",
                    quoted_path(&self.path)
                ),
                Refusal::Outside => format!(
                    "it is outside the demo set's folder {}",
                    quoted_path(&self.path)
                ),
                Refusal::Link => "a symbolic link on the way; confined file entries reach \
                                  their file through real folders, no link followed"
                    .to_string(),
                Refusal::Nul => "the path contains a NUL character".to_string(),
                Refusal::Folder => "it is a directory".to_string(),
                Refusal::Changed => "the file was replaced while it was opened".to_string(),
                Refusal::Os(code) => {
                    return cannot_read(&path, &std::io::Error::from_raw_os_error(code))
                }
            };
            let plain = matches!(why, Refusal::Folder | Refusal::Nul | Refusal::Changed);
            let (kind, limit) = if plain {
                ("cannot read", "")
            } else {
                ("refused", " (limit confine_files)")
            };
            Error::new(
                ErrorKind::Io,
                format!("{}: {kind}{limit}: {reason}", quoted_path(&path)),
            )
        };
        let file = self.open_entry(entry, &path, false).map_err(refused)?;
        DataFile::checked(file, &path, max_bytes)
    }

    /// `entry` opened for reading beneath the folder; `walk` forces the component walk
    /// (as where the kernel has no `openat2`).
    #[cfg(unix)]
    fn open_entry(
        &self,
        entry: &str,
        _path: &Path,
        walk: bool,
    ) -> std::result::Result<File, Refusal> {
        if Path::new(entry).is_absolute() {
            return Err(Refusal::Absolute);
        }
        if entry.contains('\0') {
            return Err(Refusal::Nul);
        }
        #[cfg(target_os = "linux")]
        if !walk {
            if let Some(result) = beneath::open(&self.fd, entry) {
                return result;
            }
        }
        #[cfg(not(target_os = "linux"))]
        let _ = walk; // the walk is the only way
        walk::open(&self.fd, entry)
    }

    #[cfg(not(unix))]
    fn open_entry(
        &self,
        entry: &str,
        path: &Path,
        _walk: bool,
    ) -> std::result::Result<File, Refusal> {
        // Without descriptors relative to a folder: the resolved path is checked, then
        // opened (a link changed in between is not seen).
        if Path::new(entry).is_absolute() {
            return Err(Refusal::Absolute);
        }
        let root = self
            .path
            .canonicalize()
            .map_err(|e| Refusal::Os(e.raw_os_error().unwrap_or(0)))?;
        let target = path
            .canonicalize()
            .map_err(|e| Refusal::Os(e.raw_os_error().unwrap_or(0)))?;
        if !target.starts_with(&root) {
            return Err(Refusal::Outside);
        }
        File::open(&target).map_err(|e| Refusal::Os(e.raw_os_error().unwrap_or(0)))
    }
}

/// The flags of every open for reading: no waiting for a writer, no controlling
/// terminal, not inherited by child processes.
#[cfg(unix)]
const READ_FLAGS: libc::c_int =
    libc::O_RDONLY | libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC;

/// The kernel resolves the whole path beneath the folder (Linux 5.6 and later).
#[cfg(target_os = "linux")]
mod beneath {
    use super::{Refusal, READ_FLAGS};
    use std::fs::File;
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    use std::sync::atomic::{AtomicBool, Ordering};

    /// Set once the kernel answered that it has no `openat2`.
    static MISSING: AtomicBool = AtomicBool::new(false);

    /// `entry` opened beneath `folder`, or `None` when the kernel has no `openat2`.
    pub(super) fn open(
        folder: &OwnedFd,
        entry: &str,
    ) -> Option<std::result::Result<File, Refusal>> {
        if MISSING.load(Ordering::Relaxed) {
            return None;
        }
        let name = std::ffi::CString::new(entry).ok()?;
        // First without opening the file for reading (O_PATH): a device or FIFO is
        // refused before it is opened; then for reading, the same file or nothing.
        let probe = match openat2(folder, &name, libc::O_PATH | libc::O_CLOEXEC) {
            Ok(fd) => fd,
            Err(code) if code == libc::ENOSYS || code == libc::EPERM => {
                MISSING.store(true, Ordering::Relaxed);
                return None;
            }
            Err(code) => return Some(Err(refusal(code))),
        };
        let before = match super::walk::identity(probe.as_raw_fd()) {
            Ok(identity) => identity,
            Err(refusal) => return Some(Err(refusal)),
        };
        if !before.regular {
            // The data-file checks name what it is.
            return Some(super::walk::reopen(probe));
        }
        let file = match openat2(folder, &name, READ_FLAGS) {
            Ok(fd) => File::from(fd),
            Err(code) => return Some(Err(refusal(code))),
        };
        match super::walk::identity(file.as_raw_fd()) {
            Ok(after) if after.same_file(&before) => Some(Ok(file)),
            Ok(_) => Some(Err(Refusal::Changed)),
            Err(refusal) => Some(Err(refusal)),
        }
    }

    fn refusal(code: i32) -> Refusal {
        match code {
            libc::EXDEV => Refusal::Outside,
            libc::ELOOP => Refusal::Link,
            code => Refusal::Os(code),
        }
    }

    /// openat2(2) with RESOLVE_BENEATH | RESOLVE_NO_SYMLINKS | RESOLVE_NO_MAGICLINKS.
    fn openat2(
        folder: &OwnedFd,
        name: &std::ffi::CStr,
        flags: libc::c_int,
    ) -> Result<OwnedFd, i32> {
        // SAFETY: open_how is plain data; zeroed is its documented default.
        let mut how: libc::open_how = unsafe { std::mem::zeroed() };
        how.flags = flags as u64;
        how.resolve =
            libc::RESOLVE_BENEATH | libc::RESOLVE_NO_SYMLINKS | libc::RESOLVE_NO_MAGICLINKS;
        // The kernel asks for a retry when a rename elsewhere raced with a `..`.
        for _ in 0..64 {
            // SAFETY: a valid descriptor, a NUL-terminated path and an open_how of the
            // size given.
            let fd = unsafe {
                libc::syscall(
                    libc::SYS_openat2,
                    folder.as_raw_fd(),
                    name.as_ptr(),
                    &how as *const libc::open_how,
                    std::mem::size_of::<libc::open_how>(),
                )
            };
            if fd >= 0 {
                // SAFETY: the kernel just gave this descriptor to nobody else.
                return Ok(unsafe { OwnedFd::from_raw_fd(fd as libc::c_int) });
            }
            let code = std::io::Error::last_os_error().raw_os_error().unwrap_or(0);
            if code != libc::EAGAIN && code != libc::EINTR {
                return Err(code);
            }
        }
        Err(libc::EAGAIN)
    }
}

/// One component at a time, each opened with `O_NOFOLLOW` relative to the folder
/// opened before it; `..` goes back to a folder already held, never through the file
/// system.
#[cfg(unix)]
mod walk {
    use super::{Refusal, READ_FLAGS};
    use std::fs::File;
    use std::os::fd::{AsFd, AsRawFd, BorrowedFd, FromRawFd, OwnedFd};
    use std::os::unix::ffi::OsStrExt;
    use std::path::{Component, Path};

    /// What a descriptor is: its file, and whether it is a regular one.
    pub(super) struct Identity {
        device: u64,
        inode: u64,
        pub(super) regular: bool,
    }

    impl Identity {
        pub(super) fn same_file(&self, other: &Identity) -> bool {
            (self.device, self.inode) == (other.device, other.inode)
        }
    }

    pub(super) fn identity(fd: libc::c_int) -> Result<Identity, Refusal> {
        // SAFETY: fstat writes into the zeroed struct it is given.
        let mut stat: libc::stat = unsafe { std::mem::zeroed() };
        if unsafe { libc::fstat(fd, &mut stat) } != 0 {
            return Err(Refusal::Os(last_error()));
        }
        let kind = stat.st_mode & libc::S_IFMT;
        if kind == libc::S_IFLNK {
            return Err(Refusal::Link);
        }
        #[allow(clippy::unnecessary_cast)] // the fields' types differ between targets
        Ok(Identity {
            device: stat.st_dev as u64,
            inode: stat.st_ino as u64,
            regular: kind == libc::S_IFREG,
        })
    }

    /// A descriptor that is not a regular file, as a `File` whose checks name what it
    /// is (it is never read).
    pub(super) fn reopen(fd: OwnedFd) -> Result<File, Refusal> {
        Ok(File::from(fd))
    }

    fn last_error() -> i32 {
        std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
    }

    fn openat(
        folder: BorrowedFd,
        name: &std::ffi::OsStr,
        flags: libc::c_int,
    ) -> Result<OwnedFd, i32> {
        let name = std::ffi::CString::new(name.as_bytes()).map_err(|_| libc::EINVAL)?;
        loop {
            // SAFETY: a valid descriptor and a NUL-terminated name.
            let fd = unsafe { libc::openat(folder.as_raw_fd(), name.as_ptr(), flags) };
            if fd >= 0 {
                // SAFETY: the kernel just gave this descriptor to nobody else.
                return Ok(unsafe { OwnedFd::from_raw_fd(fd) });
            }
            let code = last_error();
            if code != libc::EINTR {
                return Err(code);
            }
        }
    }

    /// Whether `name` in `folder` is a symbolic link (to name the refusal right).
    fn is_link(folder: BorrowedFd, name: &std::ffi::OsStr) -> bool {
        let Ok(name) = std::ffi::CString::new(name.as_bytes()) else {
            return false;
        };
        // SAFETY: fstatat writes into the zeroed struct it is given.
        let mut stat: libc::stat = unsafe { std::mem::zeroed() };
        let found = unsafe {
            libc::fstatat(
                folder.as_raw_fd(),
                name.as_ptr(),
                &mut stat,
                libc::AT_SYMLINK_NOFOLLOW,
            )
        };
        found == 0 && stat.st_mode & libc::S_IFMT == libc::S_IFLNK
    }

    /// `entry` (relative, no NUL) opened for reading beneath `folder`.
    pub(super) fn open(folder: &OwnedFd, entry: &str) -> Result<File, Refusal> {
        let components: Vec<Component> = Path::new(entry).components().collect();
        let mut held: Vec<OwnedFd> = Vec::new();
        for (index, component) in components.iter().enumerate() {
            let here = held.last().map_or(folder.as_fd(), |fd| fd.as_fd());
            match component {
                Component::CurDir => {}
                Component::ParentDir => {
                    if held.pop().is_none() {
                        return Err(Refusal::Outside);
                    }
                }
                Component::Normal(name) if index + 1 == components.len() => {
                    return open_last(here, name);
                }
                Component::Normal(name) => {
                    let flags =
                        libc::O_RDONLY | libc::O_DIRECTORY | libc::O_NOFOLLOW | libc::O_CLOEXEC;
                    match openat(here, name, flags) {
                        Ok(fd) => held.push(fd),
                        Err(code) if code == libc::ELOOP || is_link(here, name) => {
                            return Err(Refusal::Link)
                        }
                        Err(code) => return Err(Refusal::Os(code)),
                    }
                }
                Component::RootDir | Component::Prefix(_) => return Err(Refusal::Absolute),
            }
        }
        // Ends with `..` or names nothing: a folder.
        Err(Refusal::Folder)
    }

    /// The file `name` in `folder`, not a symbolic link, checked before it is opened for
    /// reading and after: the same file.
    fn open_last(folder: BorrowedFd, name: &std::ffi::OsStr) -> Result<File, Refusal> {
        #[cfg(target_os = "linux")]
        let probe_flags = libc::O_PATH | libc::O_NOFOLLOW | libc::O_CLOEXEC;
        #[cfg(not(target_os = "linux"))]
        let probe_flags = libc::O_RDONLY | libc::O_NONBLOCK | libc::O_NOFOLLOW | libc::O_CLOEXEC;
        let probe = match openat(folder, name, probe_flags) {
            Ok(fd) => fd,
            Err(libc::ELOOP) => return Err(Refusal::Link),
            Err(code) => return Err(Refusal::Os(code)),
        };
        let before = identity(probe.as_raw_fd())?;
        if !before.regular {
            return reopen(probe);
        }
        let file = match openat(folder, name, READ_FLAGS | libc::O_NOFOLLOW) {
            Ok(fd) => File::from(fd),
            Err(libc::ELOOP) => return Err(Refusal::Link),
            Err(code) => return Err(Refusal::Os(code)),
        };
        let after = identity(file.as_raw_fd())?;
        if after.same_file(&before) {
            Ok(file)
        } else {
            Err(Refusal::Changed)
        }
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use std::io::Write;

    /// Reads `file` to the end; the fault that stopped it, if any.
    fn read_all(mut file: DataFile) -> Option<Error> {
        let mut bytes = Vec::new();
        match file.read_to_end(&mut bytes) {
            Ok(_) => file
                .fault()
                .map(|f| panic!("a fault without an error: {f}")),
            Err(_) => Some(file.fault().expect("a read error is a fault")),
        }
    }

    /// Pseudo files of this machine: each file system's refused before reading, and,
    /// with that check left out, by the size rule alone (a size of 0 or 4096 that is
    /// not the content).
    #[test]
    fn pseudo_files_are_refused_by_their_file_system_and_by_their_size() {
        let mut tried = 0;
        for path in [
            "/proc/self/status",
            "/proc/self/mountinfo",
            "/proc/meminfo",
            "/sys/kernel/mm/transparent_hugepage/enabled",
            "/sys/fs/cgroup/cpu/cpu.shares",
            "/sys/fs/cgroup/unified/cgroup.controllers",
            "/sys/fs/cgroup/cgroup.controllers",
            "/sys/kernel/security/lsm",
            "/sys/kernel/debug/tracing/trace_clock",
        ] {
            let path = Path::new(path);
            let Ok(file) = File::open(path) else { continue };
            tried += 1;
            let error = DataFile::checked(file, path, u64::MAX).unwrap_err();
            assert_eq!(error.kind(), ErrorKind::Io, "{error}");
            assert!(error.message().contains("file system"), "{error}");
            let file = File::open(path).unwrap();
            let data = DataFile::checked_as(file, path, u64::MAX, false).unwrap();
            let fault = read_all(data).unwrap_or_else(|| panic!("{}: read whole", path.display()));
            assert!(fault.message().contains("not a plain data file"), "{fault}");
        }
        assert!(tried >= 3, "{tried} pseudo files found");
    }

    #[test]
    fn a_file_that_grows_or_shrinks_while_read_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.csv");
        std::fs::write(&path, "a,v\n0.1,0.5\n").unwrap();
        let data = DataFile::open(&path, u64::MAX).unwrap();
        std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(b"0.2,0.6\n")
            .unwrap();
        let fault = read_all(data).expect("refused");
        assert!(
            fault
                .message()
                .contains("more bytes than its size (12 bytes)"),
            "{fault}"
        );
        let data = DataFile::open(&path, u64::MAX).unwrap();
        std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(5)
            .unwrap();
        let fault = read_all(data).expect("refused");
        assert!(
            fault.message().contains("ended after 5 of its 20 bytes"),
            "{fault}"
        );
        // Unchanged, it reads whole.
        let data = DataFile::open(&path, u64::MAX).unwrap();
        assert!(read_all(data).is_none());
    }

    /// The layout of the confinement tests: `set/runs/run.csv`, `outer/secret/run.csv`,
    /// links in and out.
    fn layout() -> (tempfile::TempDir, PathBuf) {
        let outer = tempfile::tempdir().unwrap();
        let set = outer.path().join("set");
        std::fs::create_dir_all(set.join("runs")).unwrap();
        std::fs::create_dir_all(outer.path().join("secret")).unwrap();
        std::fs::write(set.join("runs/run.csv"), "a,v\n0.1,0.5\n0.2,0.6\n").unwrap();
        std::fs::write(outer.path().join("secret/run.csv"), "SECRET\n").unwrap();
        std::os::unix::fs::symlink("runs/run.csv", set.join("link-in.csv")).unwrap();
        std::os::unix::fs::symlink("../secret/run.csv", set.join("link-out.csv")).unwrap();
        std::os::unix::fs::symlink("runs", set.join("link-dir")).unwrap();
        (outer, set)
    }

    /// The walk (for kernels without `openat2`) keeps the same rule as the kernel's
    /// resolution.
    #[test]
    fn the_walk_and_the_kernel_agree_on_every_path() {
        let (_outer, set) = layout();
        let folder = Folder::open(&set).unwrap();
        for (entry, expected) in [
            ("runs/run.csv", None),
            ("./runs/../runs/run.csv", None),
            ("runs//./run.csv", None),
            ("link-in.csv", Some(Refusal::Link)),
            ("link-out.csv", Some(Refusal::Link)),
            ("link-dir/run.csv", Some(Refusal::Link)),
            ("../secret/run.csv", Some(Refusal::Outside)),
            ("runs/../../secret/run.csv", Some(Refusal::Outside)),
            ("runs/../../set/runs/run.csv", Some(Refusal::Outside)),
            ("/etc/passwd", Some(Refusal::Absolute)),
            ("runs/none.csv", Some(Refusal::Os(libc::ENOENT))),
        ] {
            let path = set.join(entry);
            for walk in [false, true] {
                let got = folder.open_entry(entry, &path, walk).err();
                assert_eq!(got, expected, "{entry}, walk {walk}");
            }
        }
        // A folder is no file, by either way.
        for entry in ["runs", "runs/..", "."] {
            for walk in [false, true] {
                let file = folder.open_entry(entry, &set.join(entry), walk);
                let refused = match file {
                    Ok(file) => DataFile::checked(file, &set.join(entry), u64::MAX).err(),
                    Err(_) => None,
                };
                let refused = refused.map(|e| e.message().contains("directory"));
                let walked = folder.open_entry(entry, &set.join(entry), walk).err();
                assert!(
                    refused == Some(true) || walked == Some(Refusal::Folder),
                    "{entry}, walk {walk}"
                );
            }
        }
    }

    /// The race of a folder swapped for a link while files are opened beneath: no open
    /// by the walk reaches the other folder either.
    #[test]
    fn the_walk_never_follows_a_folder_swapped_for_a_link() {
        let (outer, set) = layout();
        std::os::unix::fs::symlink(outer.path().join("secret"), set.join("runs-link")).unwrap();
        let folder = Folder::open(&set).unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (a, b) = (
            std::ffi::CString::new(set.join("runs").as_os_str().as_encoded_bytes()).unwrap(),
            std::ffi::CString::new(set.join("runs-link").as_os_str().as_encoded_bytes()).unwrap(),
        );
        let swapper = {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut swaps = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    // SAFETY: two NUL-terminated paths, swapped atomically.
                    let done = unsafe {
                        libc::renameat2(
                            libc::AT_FDCWD,
                            a.as_ptr(),
                            libc::AT_FDCWD,
                            b.as_ptr(),
                            libc::RENAME_EXCHANGE,
                        )
                    };
                    assert_eq!(done, 0);
                    swaps += 1;
                }
                swaps
            })
        };
        let (mut opened, mut escapes) = (0, 0);
        for round in 0..40_000 {
            let path = set.join("runs/run.csv");
            if let Ok(file) = folder.open_entry("runs/run.csv", &path, round % 2 == 0) {
                opened += 1;
                let mut text = String::new();
                let _ = (&file).read_to_string(&mut text);
                if text.contains("SECRET") {
                    escapes += 1;
                }
            }
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let swaps = swapper.join().unwrap();
        assert_eq!(escapes, 0, "{opened} opened, {swaps} swaps");
        assert!(opened > 0 && swaps > 1000, "{opened} opened, {swaps} swaps");
    }
}
