"""Many forward-dynamics evaluations in one compiled call (numba). Private: use
:meth:`tendoscope.model.system.System._accel_many` and ``_output_many`` (the UKF's sigma points).

Each row is :func:`tendoscope.model._kernels.accelerations` at that state (the same
kernel; equal to round-off, the compiler may fuse multiply-adds differently once inlined):
the batch only removes the Python call per state (about 7 us of 25 us at 7 DoF).
"""

from __future__ import annotations

from numba import njit

from tendoscope.model._kernels import accelerations, tendon_terms


@njit(cache=True)
def accelerations_many(Q, QD, u_a, UE, has_grav, args, K, D, work, out):
    """``out[p] = accelerations(Q[p], QD[p], u_a, UE[p], ...)`` for every row ``p``;
    ``args``, ``work`` the model's kernel argument and work tuples (in kernel order)."""
    for p in range(Q.shape[0]):
        out[p] = accelerations(Q[p], QD[p], u_a, UE[p], has_grav, *args, K, D, *work)


@njit(cache=True)
def tendon_lengths_many(Q, W_t, Phi_n, xsn, td, tdd, l0, Ba, ya, out):
    """``out[p] = y_a(Q[p])`` (P, n_t) of the continuous tendons
    (:func:`tendoscope.model._kernels.tendon_terms`; ``Ba`` (n, n_t), ``ya`` (n_t,) work)."""
    for p in range(Q.shape[0]):
        tendon_terms(Q[p], W_t, Phi_n, xsn, td, tdd, l0, Ba, ya)
        out[p] = ya
