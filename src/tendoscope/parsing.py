"""Strict number parsing: the one parser for numbers written as text (command-line values,
recording cells and metadata, ``key=value`` specs).

Accepted: ASCII decimal numbers with an optional sign, decimal point and exponent
(``7``, ``-9.81``, ``.5``, ``1e-3``, ``2.5E+4``) and the words ``nan``/``inf``/``infinity``
(any case; callers reject them as "not finite"). Refused: digit-group underscores
(``1_0``), non-ASCII digits (full-width ``１``, Arabic-Indic ``٣``), hexadecimal, embedded
spaces, empty text. Python's own ``float()``/``int()`` accept the first two, which
turned ``--tension 1_0`` into 10 N.

Robot files are TOML and their numbers are parsed by :mod:`tomllib` (TOML itself allows
``1_000`` between digits; that is the TOML standard, not our text parsing).
"""

from __future__ import annotations

import re

_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf|infinity)",
                    re.IGNORECASE)


def parse_float(text: str) -> float:
    """``float(text)`` for strict ASCII decimal text (surrounding blanks allowed);
    :class:`ValueError` otherwise. Non-finite words give ``nan``/``inf``."""
    s = text.strip()
    # fast path: float() on ASCII text without '_' accepts exactly the grammar above
    if s.isascii() and "_" not in s and s:
        return float(s)
    raise ValueError(f"not a strict ASCII decimal number: {text!r}")


def parse_int(text: str) -> int:
    """``int(text)`` for ASCII decimal digits with an optional sign; :class:`ValueError`
    otherwise (no ``_``, no non-ASCII digits, no ``2.0``)."""
    s = text.strip()
    if not _INT.fullmatch(s):
        raise ValueError(f"not a strict ASCII decimal integer: {text!r}")
    return int(s)


def is_strict_float(text: str) -> bool:
    """Whether :func:`parse_float` accepts ``text`` (the documented grammar)."""
    return _FLOAT.fullmatch(text.strip()) is not None
