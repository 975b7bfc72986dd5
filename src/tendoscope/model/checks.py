"""Input validation shared by the model and the layers above it (``model.checks``): the one
gate of arrays entering compiled code (:func:`check_vector`)."""

from __future__ import annotations

import math

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError


def check_vector(field: str, x, n: int, what: str, limit: str | None = None,
                 flatten: bool = False) -> np.ndarray:
    """The one gate of arrays entering compiled code: ``x`` as a C-contiguous float64 vector
    of exactly ``n`` finite real numbers (ints and floats only: no strings, booleans,
    complex or objects), each within ``tendoscope.limits.LIMITS[limit]`` if given.
    ``flatten`` accepts any shape with ``n`` elements. :class:`InputError` naming ``field``
    otherwise (``what`` says what the numbers are, with units). A valid float64 vector is
    returned as is (no copy; a few microseconds per call)."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,) and x.flags.c_contiguous:
        a = x
    else:
        try:
            a = np.asarray(x)
        except Exception:  # ragged sequences and the like
            raise InputError(field, x, f"{n} numbers: {what}") from None
        if a.dtype.kind not in "iuf" or (a.ndim != 1 and not flatten) or a.size != n:
            shown = a.shape if a.dtype.kind in "iufb" else x
            raise InputError(field, shown, f"a vector of {n} real numbers: {what}")
        a = np.ascontiguousarray(a, dtype=np.float64).reshape(n)
    vals = a.tolist()
    if not all(map(math.isfinite, vals)):
        raise InputError(field, vals, f"finite numbers: {what}")
    if limit is not None and vals and max(map(abs, vals)) > limits.LIMITS[limit].hi:
        for i, v in enumerate(vals):
            limits.check(f"{field}[{i}]", v, limit)
    return a
