"""Echoing user text safely: values in messages are cut to a length and their control
characters (ANSI escapes, newlines) escaped, so a message stays one printable line. Used by
:mod:`tendoscope.errors` and re-exported by :mod:`tendoscope.limits`; imports nothing of
tendoscope."""

from __future__ import annotations

MAX_ECHO_CHARS = 60
"""Longest value echoed in an error or warning message [characters]."""
MAX_PATH_ECHO_CHARS = 4096
"""Longest file path echoed in an error message [characters] (PATH_MAX)."""


def shorten(value, n: int = MAX_ECHO_CHARS) -> str:
    """``repr(value)``, at most ``n`` characters, with control characters escaped (safe to
    print on a terminal). A value too deeply nested to ``repr`` is named by its type."""
    try:
        r = repr(value)
    except (RecursionError, MemoryError):
        r = f"<a {type(value).__name__} nested too deeply to show>"
    s = escape_control(r)
    return s if len(s) <= n else s[: n - 12] + f"...({len(s)} chars)"


def escape_control(s: str) -> str:
    """``s`` with control characters (ANSI escapes, newlines, ...) written as ``\\xNN``."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in s)
