"""Atomic file output: write beside the target, then rename, so a target is never half-written.

Temporary files are named ``.NAME.<host>.<pid>.<random>.part`` (``NAME`` the target's file name, ``<host>`` this
machine's host name with every character other than letters, digits and ``-`` replaced by ``_``, ``<pid>`` the
writing process). A process killed outright (SIGKILL, power loss) cannot delete its temporary file; the next
:func:`atomic_path` for the same target removes such a file when its host is this host and its process no longer
exists. Files of live processes, of other hosts, of other targets, and names of any other form are never touched.

A write that fails (disk full, quota, file too large, I/O error, read-only or permission denied, also when HDF5
reports it) becomes one :class:`WriteFailed` (an :class:`~pipelines.errors.OutputError`) naming the target; the
temporary is removed and the target is left as it was (:func:`write_failure`).
"""

from __future__ import annotations

import errno
import os
import re
import socket
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError

__all__ = ["atomic_path", "check_target", "check_directory", "stale_temporaries", "temporary_prefix", "WriteFailed",
           "write_failure"]

_WRITABLE = os.W_OK | os.X_OK  # a directory one can create and rename files in


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9-]", "_", socket.gethostname()) or "_"


def temporary_prefix(target) -> str:
    """The file-name prefix of this process's temporary files for ``target``: ``.NAME.<host>.<pid>.``."""
    return f".{Path(target).name}.{_host()}.{os.getpid()}."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    except (OverflowError, ValueError):  # not a pid this system can have: not ours to judge, keep the file
        return True
    return True


def stale_temporaries(target, directories: bool = False) -> list[Path]:
    """Temporary files of ``target`` left by dead processes of this host (see the module docstring); with
    ``directories``, staging folders of that name instead (``aeromodal run``'s figures). A ``target`` named
    ``*`` stands for every target in its directory (one scan for a folder of many files, e.g. a checkpoint)."""
    target = Path(target)
    parent = target.parent if str(target.parent) else Path(".")
    name = ".+" if target.name == "*" else re.escape(target.name)
    pattern = re.compile(rf"^\.{name}\.(?P<host>[A-Za-z0-9_-]+)\.(?P<pid>[0-9]+)\.[a-z0-9_]+\.part$")
    host, me = _host(), os.getpid()
    out = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return out
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None or m["host"] != host:
            continue
        pid = int(m["pid"])
        if pid == me or pid <= 0 or _pid_alive(pid):
            continue
        try:
            mode = entry.stat(follow_symlinks=False).st_mode
            if not (stat.S_ISDIR(mode) if directories else stat.S_ISREG(mode)):
                continue
        except OSError:
            continue
        out.append(Path(entry.path))
    return sorted(out)


def remove_stale(target) -> None:
    """Remove the temporary files of ``target`` (or, for a ``target`` named ``*``, of every file in its directory)
    left by dead processes of this host; those of live processes and anything else are left alone."""
    for p in stale_temporaries(target):
        try:
            p.unlink()
        except OSError:  # gone already, or not ours to delete after all: leave it
            pass


def remove_stale_staging(target) -> None:
    """Remove the staging folders of ``target`` (``.NAME.<host>.<pid>.<random>.part/``) left by dead processes of
    this host; those of live processes and anything else are left alone."""
    import shutil

    for p in stale_temporaries(target, directories=True):
        shutil.rmtree(p, ignore_errors=True)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


#: errno values that mean "this file could not be written" (not a bug, not a bad input): the user's to fix
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS, errno.EACCES,
                          errno.EPERM})
# how HDF5 (through h5py) reports a failed write: "file write failed: ... errno = 28, error message = '...'"
_H5_ERRNO = re.compile(r"\berrno = ([0-9]+)")


class WriteFailed(OutputError):
    """A file could not be written (disk full, quota, read-only, ...); one line naming the file.

    Attributes
    ----------
    path : Path
        The file named in the message [path].
    errno : int or None
        The operating system's error number.
    """

    def __init__(self, path, code, hint: str | None = None):
        self.path, self.errno = Path(path), code
        path = _shown(self.path)
        reason = os.strerror(code) if code else "the write failed"
        name = errno.errorcode.get(code, "") if code else ""
        if hint is None:
            hint = ("the file is left as it was; "
                    + ("free some space or " if code in (errno.ENOSPC, errno.EDQUOT) else "")
                    + "choose another output directory")
        super().__init__(f"cannot write {str(path)!r}: {reason}" + (f" ({name}; {hint})" if name else f" ({hint})"))


def _shown(path: Path) -> Path:
    """``path`` as the user knows it: a temporary of this process (a staging directory such as the figures' of
    ``aeromodal run``, or a nested temporary) shown by the name it is renamed to."""
    own = re.compile(rf"^\.(?P<name>.+)\.{re.escape(_host())}\.{os.getpid()}\.[a-z0-9_]+\.part$")
    parts = [m["name"] if (m := own.match(part)) else part for part in path.parts]
    return Path(*parts) if parts else path


def _names(exc: OSError, tmp: Path) -> bool:
    """Whether ``exc`` is about ``tmp`` (its file name, or none: a write on an open file has no name)."""
    names = [n for n in (exc.filename, exc.filename2) if n is not None]
    return not names or any(Path(os.fsdecode(n)) == tmp for n in names if isinstance(n, (str, bytes, os.PathLike)))


def write_failure(exc: BaseException, tmp, target, hint: str | None = None) -> WriteFailed | None:
    """The :class:`WriteFailed` for ``target`` if ``exc`` is a failed write of ``tmp``, else None.

    Parameters
    ----------
    exc : BaseException
        What the writing raised.
    tmp : path-like
        The file being written (the temporary) [path].
    target : path-like
        The file to name in the message [path].
    hint : str, optional
        What to do, for the message (default: the target is left as it was; free some space or write elsewhere).

    A failed write is: an :class:`OSError` with an errno of :data:`WRITE_ERRNOS` that names ``tmp`` or no file
    (a read error of an input names the input and stays as it is); an HDF5 "file write failed" (OSError or
    RuntimeError from h5py) whose message names ``tmp``; a :class:`WriteFailed` of ``tmp`` itself (a nested
    atomic write). Anything else (a bug, an interrupt, a bad input) is not.
    """
    tmp = Path(tmp)
    if isinstance(exc, WriteFailed):
        return WriteFailed(target, exc.errno, hint) if exc.path == tmp else None
    if isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS and _names(exc, tmp):
        return WriteFailed(target, exc.errno, hint)
    text = str(exc)
    if isinstance(exc, (OSError, RuntimeError)) and "file write failed" in text and str(tmp) in text:
        m = _H5_ERRNO.search(text)
        return WriteFailed(target, int(m[1]) if m and int(m[1]) > 0 else None, hint)
    return None


def check_target(target, force: bool, inputs=()) -> None:
    """Raise :class:`OutputError` unless ``target`` can be (over)written.

    Parameters
    ----------
    target : path-like
        The output file [path].
    force : bool
        Whether an existing ``target`` may be replaced.
    inputs : iterable of path-like, optional
        Files the command reads (the study and its includes, the result file being exported) [path]. The
        target may never be one of them, even with ``force`` (same path, symlink or hard link).

    Checks, before any work: the directory exists and is writable (and searchable), ``target`` is not a
    directory, not one of ``inputs``, does not exist unless ``force``, and is itself writable if it exists.
    """
    target = Path(target)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        if parent.exists():
            raise OutputError(f"cannot write {str(target)!r}: {str(parent)!r} is not a directory")
        raise OutputError(f"cannot write {str(target)!r}: directory {str(parent)!r} does not exist")
    if target.is_dir():
        raise OutputError(f"cannot write {str(target)!r}: it is a directory; give a file name")
    if target.exists():
        for p in inputs:
            if p is not None and Path(p).exists() and _same_file(target, Path(p)):
                raise OutputError(f"cannot write {str(target)!r}: it is the input file {str(p)!r} of this command, "
                                  f"which would be destroyed; choose another output file")
    if not os.access(parent, _WRITABLE):
        raise OutputError(f"cannot write {str(target)!r}: directory {str(parent)!r} is not writable "
                          f"(permission denied); choose another output directory")
    if target.exists():
        if not force:
            raise OutputError(f"{str(target)!r} exists; pass --force to overwrite it")
        if not os.access(target, os.W_OK):
            raise OutputError(f"cannot overwrite {str(target)!r}: the file is read-only (permission denied); "
                              f"make it writable or choose another output file")


def check_directory(path, purpose: str = "figures") -> None:
    """Raise :class:`OutputError` unless files can be written into directory ``path`` (created if missing).

    Parameters
    ----------
    path : path-like
        The directory [path].
    purpose : str
        What goes into it, for the message ("figures", "the cache", ...).

    ``path`` must not be a file; if it exists it must be writable, else its nearest existing ancestor must be a
    writable directory (so that it can be created).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"cannot write {purpose} into {str(p)!r}: it is a file, not a directory")
    if p.is_dir():
        if not os.access(p, _WRITABLE):
            raise OutputError(f"cannot write {purpose} into {str(p)!r}: the directory is not writable "
                              f"(permission denied); choose another directory")
        return
    ancestor = p.absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"cannot create {str(p)!r} for {purpose}: {str(ancestor)!r} is a file, not a directory")
    if not os.access(ancestor, _WRITABLE):
        raise OutputError(f"cannot create {str(p)!r} for {purpose}: directory {str(ancestor)!r} is not writable "
                          f"(permission denied); choose another directory")


@contextmanager
def atomic_path(target, force: bool = True, inputs=(), hint: str | None = None, clean: bool = True):
    """Yield a temporary path beside ``target``; on success rename it onto ``target``, on failure delete it.

    Parameters
    ----------
    target : path-like
        The final file [path].
    force : bool
        With ``False`` an existing ``target`` is an :class:`OutputError` (nothing is overwritten).
    inputs : iterable of path-like, optional
        Files the target may not be (:func:`check_target`) [path].
    hint : str, optional
        What the user should do when the write fails, for the message of :class:`WriteFailed`.
    clean : bool
        Remove stale temporaries of ``target`` first (default); a writer of many files in one folder passes
        False and calls :func:`remove_stale` once for the folder instead of scanning it for every file.

    The temporary file is ``.NAME.<host>.<pid>.<random>.part``; stale ones of dead processes of this host for
    the same target are removed first (module docstring). The complete temporary is fsynced before the rename
    (a crash right after cannot leave an empty target). A failed write of the temporary (disk full, ... see
    :func:`write_failure`) raises :class:`WriteFailed` naming ``target``; every other exception of the body
    (an interrupt, a bug, a read error of an input) propagates as itself. The temporary is removed either way.
    """
    target = Path(target)
    parent = target.parent if str(target.parent) else Path(".")
    check_target(target, force, inputs)
    if clean:  # a writer of many files in one folder passes False and calls remove_stale(folder / "*") once
        remove_stale(target)
    try:
        fd, name = tempfile.mkstemp(prefix=temporary_prefix(target), suffix=".part", dir=parent)
    except OSError as exc:  # e.g. no inode left, a read-only file system
        if exc.errno in WRITE_ERRNOS:
            raise WriteFailed(target, exc.errno, hint) from None
        raise
    tmp = Path(name)
    try:
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a result gets the user's usual permissions
        yield tmp
        _fsync(tmp)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:  # gone already, or the file system refuses even that: the original error matters
            pass
        failed = write_failure(exc, tmp, target, hint)
        if failed is not None:
            raise failed from None
        raise


def _fsync(path: Path) -> None:
    """Flush ``path``'s data to the device (a full disk or quota can show only here, e.g. on NFS)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
