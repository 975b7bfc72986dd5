"""A slowly drifting load-cell offset as part of the estimated state (issue 18, item 3).

A load cell reads ``T_read = g T + o`` (``load_gain`` g, ``load_offset`` o of a tendon;
:class:`~tendoscope.estimation.tendon_effects.LoadCellCorrection` turns the readings back
into tensions with the robot file's ``o``). When the offset drifts, ``o + d`` with an
unknown ``d`` [N] per tendon, the true actuator force is ``u_a = (u_read + o + d) / g``, so
the drift acts on the dynamics exactly like an input-side bias ``Ba(q) d / g``. The
observer carries ``d`` as a random walk of intensity ``offset_drift`` [N/sqrt(s)]::

    [q; qdot; d]' = [[0, I, 0], [-M^-1 K, -M^-1 (C + D), M^-1 Ba G^-1], [0, 0, 0]] [q; qdot; d]
                    + [0; M^-1 [Ba, Be] u; 0],       y = [C(x), 0] [q; qdot; d] + z

(``G = diag(g)``). This is the structure of the unknown-load augmentation
(:class:`~tendoscope.estimation.load.LoadAugmentation`) with the actuator columns of ``B``
in place of the unit point-load columns, and :class:`OffsetAugmentation` offers the same
interface to the SDRE observer.

Observability: at the eigenvalue 0 of the random walk the PBH vector ``[xi; v]`` solves
``A xi + G_d v = 0``, ``C xi = 0``, i.e. ``O_d v = 0`` with the static map
``O_d = -C A^-1 G_d = Ba^T K^-1 Ba / g`` (the tendon-space compliance [m/N]): with the tendon
length readings every offset is observable wherever the tendons bend the rod
independently. :class:`OffsetAugmentation` runs the PBH test
(:func:`~tendoscope.estimation.pbh.pbh_test`) of the augmented pair at the reference state
(default the rest state), with and without the SDRE's ``alpha`` shift, and refuses
(:class:`~tendoscope.errors.InputError`) a robot where it is not detectable.

Only the SDRE observer takes it today (the Kalman filters' load columns enter through the
external-load inputs of :attr:`LoadAugmentation.load_model`; the offset enters through the
actuator inputs, which they do not augment yet); it does not combine with unknown loads
(a tip load and a tension offset act on the tendon readings through nearly the same static
map, so together they are not separable from the tendon lengths alone).
"""

from __future__ import annotations

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.estimation.load import LOAD_STATUS_ESTIMATED, LoadEstimate
from tendoscope.estimation.sdc import SDC, sdc_form, sdc_unchecked
from tendoscope.model.gvs import GVSModel, check_vector

OFFSET_PBH_RTOL = 1e-8
"""Relative PBH margin below which the augmented pair counts as not detectable
(:func:`~tendoscope.estimation.pbh.pbh_test`): above round-off of the balanced pair, far
below the margin of a well-posed robot (2.3e-5 on the one-tendon prototype,
``ky=3,ex=1``); two tendons with the same path give about 1e-16 (only the sum of their
offsets is seen)."""


class OffsetAugmentation:
    """Augments a model's state with the drift ``d`` [N] of each load cell's offset.

    Parameters
    ----------
    model : GVSModel
        The observer's model (its robot's ``load_gain`` / ``load_offset`` are the calibration
        the drift is added to).
    offset_drift : float
        Random-walk intensity [N/sqrt(s)] of each offset (for the SDRE: its weight in ``Q``,
        ``offset_drift^2``).
    x_ref : array, optional
        Reference state ``[q, qdot]`` of the detectability check (default rest).
    alpha : float
        The observer's decay-rate shift [1/s]: the shifted pair must be detectable too.
    """

    def __init__(self, model: GVSModel, offset_drift: float, x_ref=None, alpha: float = 0.0):
        from tendoscope.model.tendons import load_cell

        self.model = model
        self.offset_drift = check_finite("offset_drift", offset_drift, positive=True, unit="N/sqrt(s)")
        self.n, self.n_a, self.n_e = model.n, model.n_a, model.n_e
        self.n_w = self.n_a
        self.gain, self.base_offset = load_cell(model.robot.tendons)
        self.labels = [f"offset{i + 1}" for i in range(self.n_a)]   # tendon 1..n_a
        self.status = [LOAD_STATUS_ESTIMATED] * self.n_a
        x_ref = np.zeros(2 * self.n) if x_ref is None else np.asarray(x_ref, dtype=float)
        self.pbh = self.check_detectable(x_ref, alpha)

    @property
    def nx(self) -> int:
        """Size of the augmented state ``[q, qdot, d]``."""
        return 2 * self.n + self.n_w

    def noise(self, default=None) -> np.ndarray:
        """Random-walk intensities [N/sqrt(s)] of the offsets (``default`` is not used: the
        intensity is always given)."""
        return np.full(self.n_w, self.offset_drift)

    def estimate(self, d) -> LoadEstimate:
        """The estimated offsets [N] (calibrated offset plus drift), labelled ``offset<i>`` (tendon ``i`` = 1..n_a)."""
        return LoadEstimate(self.base_offset + np.asarray(d, dtype=float), list(self.status), list(self.labels))

    def weak_projector(self) -> np.ndarray:
        """No weak directions (every offset is detectable, checked at construction): the
        SDRE's ``alpha`` shift applies to all of them."""
        return np.zeros((self.n_w, self.n_w))

    def sdc(self, x, u_a=None, u_e=None, *, checked: bool = True, measurement=None) -> SDC:
        """SDC form of ``x = [q, qdot, d]`` (module docstring); ``u`` stays ``[u_a; u_e]``,
        ``u_a`` corrected with the calibrated offset. ``checked``, ``measurement``: as
        :meth:`LoadAugmentation.sdc <tendoscope.estimation.load.LoadAugmentation.sdc>`."""
        n2 = 2 * self.n
        if checked:
            x = check_vector("x", x, self.nx, "augmented state [q, qdot, offset drifts [N]]")
            ua = np.zeros(self.n_a) if u_a is None else self.model.check_u_a(u_a)
            ue = self.model.check_u_e(u_e)
            s = sdc_form(self.model, x[:n2], ua, ue)
        else:
            ua, ue = u_a, u_e
            s = sdc_unchecked(self.model, x[:n2], ua, ue)
        N = self.nx
        A = np.zeros((N, N))
        A[:n2, :n2] = s.A
        A[:n2, n2:] = s.B[:, :self.n_a] / self.gain[None, :]
        Cx, z = (s.C, s.z) if measurement is None else measurement.sdc(x[:n2])
        B = np.zeros((N, s.B.shape[1]))
        B[:n2] = s.B
        C = np.zeros((Cx.shape[0], N))
        C[:, :n2] = Cx
        return SDC(A, B, C, z, np.concatenate([ua, ue]))

    def output_map(self, x=None) -> np.ndarray:
        """Static offset-to-output map ``O_d = -C A^-1 G_d`` (n_y, n_a) [m/N] at ``x = [q, qdot]``."""
        n2 = 2 * self.n
        x = np.zeros(n2) if x is None else np.asarray(x, dtype=float)[:n2]
        s = self.sdc(np.concatenate([x, np.zeros(self.n_w)]))
        return -s.C[:, :n2] @ np.linalg.solve(s.A[:n2, :n2], s.A[:n2, n2:])

    def check_detectable(self, x_ref, alpha: float = 0.0):
        """The PBH test of the augmented pair at ``x_ref`` (and of the ``alpha``-shifted one);
        an :class:`InputError` when either is not detectable. Returns the shifted result."""
        from tendoscope.estimation.pbh import pbh_test

        s = self.sdc(np.concatenate([np.asarray(x_ref, dtype=float)[:2 * self.n], np.zeros(self.n_w)]))
        res = None
        for a in sorted({0.0, float(alpha)}):
            res = pbh_test(s.A, s.C, alpha=a, rtol=OFFSET_PBH_RTOL)
            if not res.detectable:
                bad = ", ".join(f"{z.real:.3g}{z.imag:+.3g}j" for z in res.unobservable[:3])
                raise InputError("offset_drift", self.offset_drift,
                                 f"a robot whose load-cell offsets are detectable from its readings "
                                 f"(PBH at the reference state, alpha = {a:g}/s: undetectable modes at {bad})")
        return res
