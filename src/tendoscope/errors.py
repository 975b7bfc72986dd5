"""Error types for user-facing validation.

Every error raised for a user mistake names the field, the value given and what was
expected, so the command-line tool can print one clear line instead of a traceback.
"""

from __future__ import annotations


class TendoscopeError(Exception):
    """Base class of all errors tendoscope raises on purpose."""


class InputError(TendoscopeError):
    """A user-supplied value is invalid.

    Deliberately *not* a :class:`ValueError`: code that catches ``ValueError`` from a parser
    (``float("x")``, :mod:`tomllib`, :mod:`json`) must not swallow an ``InputError`` raised
    inside the same ``try`` and replace its message (a robot file over the size limit was
    once reported as "expected an existing robot .toml file"). Catch :class:`InputError` (or
    :class:`TendoscopeError`) for every input problem tendoscope reports.

    Parameters
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"rod.E"`` or ``"tendons[1].offset"``.
    value : object
        The value that was given.
    expected : str
        What was expected instead, in words ("a finite number > 0 [Pa]").
    full : bool
        Echo a long value (a file path) up to :data:`tendoscope.text.MAX_PATH_ECHO_CHARS`
        characters instead of :data:`~tendoscope.text.MAX_ECHO_CHARS`. Control
        characters are always escaped.
    """

    def __init__(self, field: str, value: object, expected: str, *, full: bool = False):
        self.field = field
        self.value = value
        self.expected = expected
        from tendoscope.text import MAX_PATH_ECHO_CHARS, escape_control, shorten

        shown = shorten(value, MAX_PATH_ECHO_CHARS) if full else shorten(value)
        super().__init__(f"{escape_control(str(field))}: got {shown}, expected {expected}")


class ConvergenceError(TendoscopeError, RuntimeError):
    """A numerical solve did not converge (statics Newton, an integrator, ...)."""


def check_finite(field: str, value: float, *, positive: bool = False, nonneg: bool = False,
                 unit: str = "") -> float:
    """Return ``float(value)`` after checking it is finite (and > 0 or >= 0 if asked).

    Raises :class:`InputError` naming ``field`` otherwise. Text is parsed strictly
    (:func:`tendoscope.parsing.parse_float`: ASCII decimal only).
    """
    import math

    from tendoscope.parsing import parse_float

    suffix = f" [{unit}]" if unit else ""
    try:
        v = parse_float(value) if isinstance(value, str) else float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field, value, "a number" + suffix) from None
    if not math.isfinite(v):
        raise InputError(field, value, "a finite number" + suffix)
    if positive and not v > 0:
        raise InputError(field, value, "a finite number > 0" + suffix)
    if nonneg and not v >= 0:
        raise InputError(field, value, "a finite number >= 0" + suffix)
    return v
