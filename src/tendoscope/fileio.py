"""Output files: every file tendoscope writes goes through :func:`atomic_write`.

A file is written to a temporary file in the same directory and then moved over the target
with :func:`os.replace`, so a reader never sees a half-written file and the old file stays
intact when anything fails (including Ctrl-C / SIGTERM: the temporary file is removed).
Directories are never created.

What may be written (:func:`check_output_file`):

- a new path in an existing, writable directory, or an existing *regular* file;
- never a directory, device node (``/dev/null``, ``/dev/stdout``), FIFO or socket;
- a **symlink** is followed: its final target (which must itself be a regular file or a
  new path) is replaced atomically and the link stays a link to it;
- a **read-only** existing file (no write permission bit set, or not writable by this
  user; also for root) is refused unless writing is forced (``--force`` on the command
  line, :func:`forcing` in Python); a forced write keeps the file's permissions;
- nothing under ``/dev``, ``/proc`` or ``/sys`` (``/dev/stdout`` is never replaced).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import stat
import tempfile

from tendoscope.errors import InputError

_SPECIAL_DIRS = ("/dev/", "/proc/", "/sys/")
"""Output paths under these are refused even when they resolve to a regular file
(``/dev/stdout`` redirected to a file, ``/proc/self/fd/N``)."""

_FORCE: contextvars.ContextVar[bool] = contextvars.ContextVar("tendoscope_force", default=False)


@contextlib.contextmanager
def forcing(force: bool = True):
    """Within this block, :func:`atomic_write` may replace read-only files (``--force``)."""
    token = _FORCE.set(bool(force))
    try:
        yield
    finally:
        _FORCE.reset(token)


def _file_mode(path) -> int:
    """Permissions for a new file: the existing file's, or ``0o666`` minus the umask."""
    try:
        return os.stat(path).st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_output_file(path, field: str = "output file", force: bool | None = None) -> str:
    """The path to write for output ``path``: ``path`` itself, or the final target of a
    symlink. It must be a new path in an existing, writable directory or an existing regular
    file (writable, unless ``force``; default: :func:`forcing` in effect). Anything else --
    a directory, device, FIFO, socket, missing or read-only directory -- raises
    :class:`InputError` naming ``field``. Directories are never created."""
    p = os.fspath(path)
    if p == "" or "\x00" in p:
        raise InputError(field, p, "a file path (non-empty, no NUL character)", full=True)
    force = _FORCE.get() if force is None else force
    target = os.path.realpath(p) if os.path.islink(p) else p
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise InputError(field, p, full=True, expected="a file path in an existing directory") from None
    except OSError as e:
        raise InputError(field, p, full=True, expected=f"a file path that can be written ({e.strerror})") from None
    via = f" (symlink to {target})" if target != p else ""
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise InputError(field, p, full=True, expected=f"a regular file or a new path, not {_kind(st.st_mode)}{via}")
    for q in {os.path.abspath(p), target}:
        if q.startswith(_SPECIAL_DIRS):
            raise InputError(field, p, full=True, expected=f"a regular file or a new path, not a device or process file{via}")
    d = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(d):
        raise InputError(field, p, full=True, expected=f"a file path in an existing directory{via}")
    if not os.access(d, os.W_OK | os.X_OK):
        raise InputError(field, p, full=True, expected=f"a file path in a writable directory{via}")
    if st is not None and not force and (not st.st_mode & 0o222 or not os.access(target, os.W_OK)):
        raise InputError(field, p, full=True, expected=f"a writable file (it is read-only{via}; --force replaces it)")
    return target


def file_identity(path) -> tuple[int, int] | None:
    """``(st_dev, st_ino)`` of the file ``path`` resolves to (symlinks followed), of standard
    input for ``"-"``, ``None`` when there is no such file (a new path)."""
    try:
        st = os.fstat(0) if os.fspath(path) == "-" else os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def same_file(a, b) -> bool:
    """Whether the paths ``a`` and ``b`` (``"-"``: standard input) name the same file: the
    same real path, or the same device and inode (hard links, bind mounts, ``< FILE``)."""
    sa, sb = os.fspath(a), os.fspath(b)
    if sa != "-" and sb != "-" and os.path.realpath(sa) == os.path.realpath(sb):
        return True
    ia, ib = file_identity(sa), file_identity(sb)
    return ia is not None and ia == ib


def check_not_input(field: str, path, inputs: dict) -> None:
    """:class:`InputError` naming ``field`` if the output ``path`` is one of the input files
    ``{field: path}`` (``"-"``: standard input, so ``estimate - --out R < R`` is refused),
    compared by :func:`same_file` (real path, device and inode). ``None`` paths are
    skipped. Call it before the input is read to the end and before anything is written."""
    if path is None:
        return
    for name, p in inputs.items():
        if p is None or (os.fspath(p) != "-" and not os.path.exists(p)):
            continue   # not a file (a preset name) or not there
        if same_file(path, p):
            what = "standard input" if os.fspath(p) == "-" else name
            raise InputError(field, os.fspath(path), full=True,
                             expected=f"a file other than the input ({what} is the same file)")


def check_distinct_outputs(paths: dict[str, str | None], inputs: dict[str, str | None] | None = None) -> None:
    """:class:`InputError` if two outputs (``{field: path}``, ``None`` = not asked for), or
    an output and an input file (``"-"``: standard input), are the same file (compared by
    real path, device and inode: :func:`same_file`)."""
    given = {f: p for f, p in paths.items() if p is not None}
    for field, p in given.items():
        check_not_input(field, p, inputs or {})
    names = list(given)
    for i, a in enumerate(names):
        for b in names[:i]:
            if same_file(given[a], given[b]):
                raise InputError(a, given[a], full=True,
                                 expected=f"a different file from {b} (the same path was given twice)")


def atomic_write(path, write, suffix: str = ".tmp", field: str = "output file") -> str:
    """Create ``path`` atomically: ``write(tmp_path)`` fills a temporary file in the same
    directory, which then replaces the target with :func:`os.replace` (the old file, if any,
    stays intact when anything fails, and the temporary file is removed). The target is
    checked with :func:`check_output_file` (a symlink's target is written). Returns
    ``path``."""
    target = check_output_file(path, field)
    d = os.path.dirname(os.path.abspath(target))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(target) + ".", suffix=suffix, dir=d)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _file_mode(target))
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return os.fspath(path)


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically (:func:`atomic_write`)."""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)

    atomic_write(path, write)
