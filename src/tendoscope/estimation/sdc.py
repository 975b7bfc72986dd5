"""State-dependent-coefficient (SDC) form of the GVS model (paper eqs. 14-15).

    x' = A(x) x + B(x) u,    y = C(x) x + z(x)

with ``x = [q; qdot]``, ``u = [u_a; u_e]``,
``A = [[0, I], [-M^-1 K, -M^-1 (C + D)]]``, ``B = [[0], [M^-1 [Ba, Be]]]``,
``C(x) = [Ba^T, 0]`` and ``z = z_a(q)`` (the output offset of eq. 12; the paper writes it
padded with zeros, but the output has ``n_a`` rows). ``A(x) x`` reproduces the dynamics
exactly because ``C(q, qdot) qdot`` is the exact Coriolis/centrifugal force.
"""

from __future__ import annotations

import numpy as np

from tendoscope.model.gvs import GVSModel, check_model
from tendoscope.model.system import SDC

__all__ = ["SDC", "sdc_form", "sdc_unchecked"]


def sdc_form(model: GVSModel, x, u_a=None, u_e=None) -> SDC:
    """The SDC matrices of eq. (15) at state ``x = [q, qdot]`` (``u_a`` default zeros,
    ``u_e`` default ones), after checking every argument:
    :meth:`model.system.sdc <tendoscope.model.system.System.sdc>`."""
    check_model(model)
    x = model.check_state(x)
    ua = np.zeros(model.n_a) if u_a is None else model.check_u_a(u_a)
    return sdc_unchecked(model, x, ua, model.check_u_e(u_e))


def sdc_unchecked(model: GVSModel, x: np.ndarray, ua: np.ndarray, ue: np.ndarray) -> SDC:
    """:func:`sdc_form` for arguments already validated by the caller (the observer's own
    state and its checked sample): float64 vectors of the right sizes, finite."""
    return model.system._sdc(x, ua, ue)
