"""Output files: every file tendoscope writes goes through :func:`atomic_write`.

A file is written to a temporary file in the same directory and then moved over the target
with :func:`os.replace`, so a reader never sees a half-written file and the old file stays
intact when anything fails. Directories are never created.
"""

from __future__ import annotations

import os
import tempfile

from tendoscope.errors import InputError


def _file_mode(path) -> int:
    """Permissions for a new file: the existing file's, or ``0o666`` minus the umask."""
    try:
        return os.stat(path).st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def check_output_file(path, field: str = "output file") -> str:
    """``path`` if a file can be created there: its directory exists (and is a directory)
    and ``path`` itself is not a directory; :class:`InputError` naming ``field`` otherwise.
    Directories are never created."""
    p = os.fspath(path)
    d = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(d) or os.path.isdir(p):
        raise InputError(field, p, "a file path in an existing directory")
    return p


def atomic_write(path, write, suffix: str = ".tmp") -> str:
    """Create ``path`` atomically: ``write(tmp_path)`` fills a temporary file in the same
    directory, which then replaces ``path`` with :func:`os.replace` (the old file, if any,
    stays intact when anything fails). Returns the path. The directory must exist
    (:func:`check_output_file`: :class:`InputError` otherwise; none is created)."""
    p = check_output_file(path)
    d = os.path.dirname(os.path.abspath(p))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(p) + ".", suffix=suffix, dir=d)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _file_mode(p))
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return p


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically (:func:`atomic_write`)."""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)

    atomic_write(path, write)
