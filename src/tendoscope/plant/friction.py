"""The plant's own friction that follows the sliding direction (issue 18).

Written separately from :mod:`tendoscope.model.friction` (which the tests compare it with):
the plant measures, after every time step, the tendon length from each intermediate hole to
the anchor from its own deformed hole positions, and moves each hole's friction state ``s``
by the Dahl law integrated exactly over the step's sliding ``d sigma = L_before - L_after``
(positive when the tendon is pulled in through the hole)::

    s <- sgn(d sigma) + (s - sgn(d sigma)) exp(-|d sigma| / delta)

with the pre-sliding length ``delta`` [m] of the tendon; the chord tensions are then
``T_j = T_{j-1} exp(-mu s_j phi_j)``. ``delta = 0`` marks a capstan tendon (``s = 1`` held).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def update_states(P, nd, delta, s, Lprev):
    """Advance the friction states ``s`` (nd,) of one tendon (entry ``j`` belongs to hole row
    ``j``; the anchor's entry is unused) from its contact points ``P`` (nd+1, 3) [m]
    (row 0 the base hole). ``Lprev`` (nd,) holds the distal lengths [m] of the last call
    (NaN: none yet) and is overwritten. Nothing moves for ``delta <= 0``."""
    if delta <= 0.0:
        return
    acc = 0.0
    for j in range(nd - 1, 0, -1):          # chord j joins contact j to contact j+1
        c = 0.0
        for a in range(3):
            c += (P[j + 1, a] - P[j, a]) ** 2
        acc += math.sqrt(c)
        # acc is now the length from contact j (hole row j-1) to the anchor
        k = j - 1
        if not math.isnan(Lprev[k]):
            ds = Lprev[k] - acc
            if ds > 0.0:
                s[k] = 1.0 + (s[k] - 1.0) * math.exp(-ds / delta)
            elif ds < 0.0:
                s[k] = -1.0 + (s[k] + 1.0) * math.exp(ds / delta)
        Lprev[k] = acc


def initial_states(n_rows: int, value: float) -> tuple[np.ndarray, np.ndarray]:
    """Fresh per-row states (all ``value``) and distal lengths (NaN: not measured yet)."""
    return np.full(n_rows, float(value)), np.full(n_rows, np.nan)


QUASI_STATIC_DAMPING = 1.0
"""Velocity damping of :func:`quasi_static_sweep` in units of the relaxation damping
(:meth:`~tendoscope.plant.rod.ElasticaPlant.relaxation_damping`, about critical for the first
bending mode) [-]. Our choice: 1, with 1 s ramps and 1 s holds the prototype follows without
overshoot and settles to 1e-6 m/s (docs/friction.md). An overshoot of 0.1 mm, a fifth of the
pre-sliding length, already moves the states by 0.4: a too fast or underdamped ramp is not
quasi-static; a heavily overdamped one lags (4x with 0.5 s holds widened the loop)."""


def quasi_static_sweep(plant, tensions, ramp_time: float = 1.0, hold_time: float = 1.0,
                       vdamp: float | None = None):
    """Drive ``plant`` (an :class:`~tendoscope.plant.rod.ElasticaPlant`) through the tension
    samples ``tensions`` (K, n_tendons) [N] quasi-statically, carrying its friction states:
    from each sample to the next the tensions ramp linearly over ``ramp_time`` [s] and then
    hold for ``hold_time`` [s], with the physical Kelvin-Voigt damping plus the velocity
    damping ``vdamp`` [1/s] (default :data:`QUASI_STATIC_DAMPING` times the relaxation
    damping). The first sample is reached from the plant's current state (for a sweep from
    rest: ``plant.relax(zeros)`` first). Returns ``(tips (K, 3) [m], y_a (K, n) [m], speed
    (K,) [m/s])``, ``speed`` the largest nodal speed left at the end of each hold."""
    T = np.asarray(tensions, dtype=float)
    T = T.reshape(len(T), -1)
    vd = QUASI_STATIC_DAMPING * plant.relaxation_damping() if vdamp is None else float(vdamp)
    tips, ys, speed = [], [], []
    prev = np.zeros(T.shape[1])
    for k in range(len(T)):
        plant.advance(ramp_time, prev, T[k], vdamp=vd)
        plant.advance(hold_time, T[k], vdamp=vd)
        prev = T[k]
        tips.append(plant.tip())
        ys.append(plant.y_a())
        speed.append(float(np.max(np.abs(plant.v))))
    return np.array(tips), np.array(ys), np.array(speed)
