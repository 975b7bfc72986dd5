"""State-dependent-coefficient (SDC) form of the GVS model (paper eqs. 14-15).

    x' = A(x) x + B(x) u,    y = C(x) x + z(x)

with ``x = [q; qdot]``, ``u = [u_a; u_e]``,
``A = [[0, I], [-M^-1 K, -M^-1 (C + D)]]``, ``B = [[0], [M^-1 [Ba, Be]]]``,
``C(x) = [Ba^T, 0]`` and ``z = z_a(q)`` (the output offset of eq. 12; the paper writes it
padded with zeros, but the output has ``n_a`` rows). ``A(x) x`` reproduces the dynamics
exactly because ``C(q, qdot) qdot`` is the exact Coriolis/centrifugal force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope.model import _kernels as kern
from tendoscope.model.gvs import GVSModel, check_model


@dataclass
class SDC:
    """SDC matrices at one state and the input ``u`` they were asked for."""

    A: np.ndarray   # (2n, 2n)
    B: np.ndarray   # (2n, n_a + n_e)
    C: np.ndarray   # (n_a, 2n)
    z: np.ndarray   # (n_a,)
    u: np.ndarray   # (n_a + n_e,) the input [u_a; u_e]

    @property
    def drift(self) -> np.ndarray:
        """``B u`` (2n,)."""
        return self.B @ self.u


def sdc_form(model: GVSModel, x, u_a=None, u_e=None) -> SDC:
    """The SDC matrices of eq. (15) at state ``x = [q, qdot]``."""
    check_model(model)
    x = model.check_state(x)
    ua = np.zeros(model.n_a) if u_a is None else model.check_u_a(u_a)
    return sdc_unchecked(model, x, ua, model.check_u_e(u_e))


def sdc_unchecked(model: GVSModel, x: np.ndarray, ua: np.ndarray, ue: np.ndarray) -> SDC:
    """:func:`sdc_form` for arguments already validated by the caller (the observer's own
    state and its checked sample): float64 vectors of the right sizes, finite."""
    n = model.n
    if not model._disk_models:
        A, B, Cy, z = _fast_sdc(model, np.ascontiguousarray(x[:n]), np.ascontiguousarray(x[n:]))
        return SDC(A, B, Cy, z, np.concatenate([ua, ue]))
    s = model.evaluate(x[:n], x[n:], ue)
    rhs = np.concatenate([s.K, s.C + s.D, s.Ba, s.Be], axis=1)
    sol = np.linalg.solve(s.M, rhs)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -sol[:, :n]
    A[n:, n:] = -sol[:, n:2 * n]
    B = np.zeros((2 * n, model.n_a + model.n_e))
    B[n:] = sol[:, 2 * n:]
    Cy = np.zeros((model.n_a, 2 * n))
    Cy[:, :n] = s.Ba.T
    return SDC(A, B, Cy, s.z_a, np.concatenate([ua, ue]))


def _fast_sdc(model: GVSModel, q, qd):
    """Compiled path of :func:`sdc_form` (continuous tendons only)."""
    n, na, ne = model.n, model.n_a, model.n_e
    b = model._buf
    A = np.empty((2 * n, 2 * n))
    B = np.empty((2 * n, na + ne))
    Cy = np.empty((na, 2 * n))
    z = np.empty(na)
    kern.sdc_matrices(q, qd, *model._args(), model.K, model.D, model.loads.has_gravity, b[0], b[1],
                      b[2], b[3], b[4], b[5], A, B, Cy, z)
    return A, B, Cy, z
