"""Unknown external loads as part of the estimated state (issue 10).

The observer state ``x = [q, qdot]`` is augmented with ``w``: the components of unknown point
wrenches (default: a force at the tip, 3 components in the spatial frame [N]; optionally the
moment [N*m] too, or more points). The load is a bounded random walk,
``w' = -w / tau + process noise`` of spectral density ``load_noise^2`` [N^2/s]
(``load_noise`` in N/sqrt(s); ``tau`` = :data:`LOAD_CORRELATION_TIME`), and enters the
dynamics as a generalised force ``Bw(q) w`` (the columns of ``Be(q)`` of unit point loads,
exactly as known point loads do in :class:`tendoscope.model.gvs.Loads`)::

    [q; qdot; w]' = [[0, I, 0], [-M^-1 K, -M^-1 (C + D), M^-1 Bw], [0, 0, -I / tau]] [q; qdot; w]
                    + [0; M^-1 [Ba, Be] u; 0],       y_a = [Ba^T, 0, 0] [q; qdot; w] + z_a

Observability of a constant load
--------------------------------
At an eigenvalue 0 of the random walk, the PBH vector ``[xi; v]`` of the augmented pair
solves ``A xi + G v = 0`` and ``C xi = 0`` (``G = [0; M^-1 Bw]``), i.e. ``O_w v = 0`` with
the *static load-to-output map* ``O_w = -C A^-1 G = Ba^T K^-1 Bw`` (n_a x n_w) [m per unit
load]: a constant load is observable exactly when it changes the tendon lengths at steady
state. So with one tendon in the x-z plane, a tip force along y (perpendicular to the
bending plane) is not observable, and the force is observable only in as many directions as
there are tendons. Such a direction would be an unobservable mode at ``alpha >= 0`` and the
Riccati equation would have no stabilising solution, so the estimator does not estimate it:

Documented behaviour for unobservable components
------------------------------------------------
:func:`select_components` visits the components in order of decreasing static gain
(column norm of ``O_w`` at the reference state, by default the model's rest state
``x = 0``; moment columns times ``L``, so that they compare as force equivalents) and keeps each one that adds a new direction: its distance from the span of the
kept columns is above :data:`LOAD_OBSERVABILITY_RTOL` times the largest column norm (at
most ``n_a`` components: one per tendon reading). Where only a combination of components
is observable (e.g. one tendon, one bending mode, a bent rod: ``Fx`` and ``Fz`` act
through the same mode), the strongest component carries it. Only the kept components
are states of the estimator; the others are **held at zero** with the status
``"unobservable"`` in :attr:`LoadEstimate.status` (never an invented value).

Load directions the readings barely see (EKF, UKF)
--------------------------------------------------
Among the kept components, the static gain of a direction can fall far below that of the
best-seen one at a bent state (three tendons, 7 N: 21 against 2-3 mm/N), where a load cannot
be told from the model's own tendon-length error yet still moves the tip. The filters' load
model there gets no new noise and forgets its estimate
(:meth:`LoadAugmentation.filter_prior`, :data:`FILTER_LOAD_SEEN_RATIO`,
:data:`FILTER_LOAD_MEMORY`; docs/estimators.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.estimation.sdc import SDC, sdc_form, sdc_unchecked
from tendoscope.model.gvs import GVSModel, Loads, PointLoad, check_vector

LOAD_OBSERVABILITY_RTOL = 0.05
"""Relative tolerance of :func:`select_components`: a load component whose static
output column lies within this fraction (of the largest column norm) of the span of the
components already kept counts as unobservable. Not a rounding level but a practical one:
on the paper's rod an axial tip force changes the tendon lengths only through elongation,
50 times less than a lateral one (about 1 mm/N against 53 mm/N), so a reduced model's
0.1 mm tendon-length error would read as several newtons of axial load."""

FILTER_LOAD_NOISE = 0.1
"""[N/sqrt(s)] default random-walk intensity of an estimated force component in the EKF and
UKF, whose noises are physical (a 0.15 N step is then tracked within about a second at
100 Hz with a steady error of a few per cent, see docs/estimators.md); moments use it times ``L`` [N*m/sqrt(s)]."""

FILTER_LOAD_NOISE_FEW_READINGS = 0.003
"""[N/sqrt(s)] the EKF's and UKF's default load intensity where the readings do not outnumber
the estimated load components (:func:`filter_load_noise`; one tendon, one component): the
same rule as :data:`SDRE_LOAD_NOISE_FEW_READINGS` (not the same value: the SDRE's is a
weight), since there the load explains every reading and the model's own tendon-length
error reads as load. Chosen when the filters took the encoder's 3e-4 m as the readings'
noise (at :data:`FILTER_LOAD_NOISE` the load then followed the model's error: phantom loads of
0.15 N RMS on unloaded runs), and re-measured with the default noise that covers the model's
error (:data:`~tendoscope.model.measurement.TENDON_MODEL_ERROR_M`): EKF mean tip error with
``--load tip`` at 0.003 / 0.01 / 0.03 / 0.1 on PyElastica runs, ``prototype_random`` 2.06 /
2.29 / 3.52 / 6.66 mm (2.16 without ``--load``), shipped example 2.28 / 2.86 / 4.30 / - mm
(2.74 without), one-tendon 0.1 N load step 9.82 / 8.89 / 8.98 / 9.95 mm (13.97 without).
0.003 is best on both unloaded runs and does no harm there; 0.01 would take up the real load
step 0.9 mm better at the cost of 0.2-0.6 mm on the unloaded runs, so 0.003 stays
(docs/estimators.md)."""

SDRE_LOAD_NOISE = 10.0
"""Default load weight of the SDRE observer, as ``load_noise`` [N/sqrt(s)]: the SDRE's
weights are not covariances (the paper's ``Q = 10 I`` on ``[q, qdot]``, ``R = 0.1 I`` on
``y_a`` [m]), so the load block ``load_noise^2`` of ``Q`` is a weight in those units, and
with ``R`` that large it must be large too to track a load step within a second. Used where
the readings outnumber the estimated load components; else
:data:`SDRE_LOAD_NOISE_FEW_READINGS`."""

SDRE_LOAD_NOISE_FEW_READINGS = 3.0
"""[N/sqrt(s)] the SDRE's default load weight (as ``load_noise``) where the readings do not
outnumber the estimated load components (one tendon, one component: the shipped example).
There the load explains every reading exactly at steady state, so the model's own
tendon-length error reads as load (a phantom of +-0.03-0.09 N at 0.1-0.5 Hz on the shipped
example, no load applied), and the load gets no decay shift (``SDREObserver.load_alpha`` =
0): its rate is set by this weight alone, a prior that a load is believed only when the
readings keep saying so for a few seconds (frozen closed-loop load pole -0.5/s at rest on the
example, -0.2/s bent at 2 N, against -2.9/s and -2.1/s with the shift of 1/s and the weight of
:data:`SDRE_LOAD_NOISE`). Measured (docs/estimators.md, "Load estimation on unloaded runs"):
mean tip error with ``--load tip`` on the shipped example 3.30 -> 2.29 mm (2.32 mm without
``--load``; 2.22 mm at weight 2, 2.53 mm at 4, 2.86 mm at 5, 4.59 mm at 10: 3 is the largest
within 3 %), on the one-tendon PyElastica ``prototype_random`` run 2.51 -> 1.59 mm (1.56 mm
without). The cost, where a load is really applied (``one_tendon_load_step.csv``, 0.1 N): the
load is taken up more slowly, 13.4 mm mean tip error against 9.6 mm before and 15.5 mm
without ``--load``."""

LOAD_CORRELATION_TIME = 10.0
"""[s] time constant ``tau`` of the load model ``w' = -w / tau + noise`` (a bounded random walk,
first-order Gauss-Markov): a prior that unknown loads are about zero unless the tendon
readings say otherwise. Without it, a load direction the tendons see only weakly (PBH
margins near 1e-8 at bent states of the shipped example) is a marginal mode nothing
corrects: the SDRE's Riccati equation has no stabilising solution there (75 failures and a
traceback on the example) and the filters' load variance grows without bound, so that
model error reads as load. With ``tau``, that mode is stable (detectable) and its variance
bounded (``load_noise^2 tau / 2``). The cost is a bias toward zero of a constant load of
about ``1 / (1 + k tau)`` (``k`` the rate at which the readings correct the load, about
1/s for the defaults: a few per cent), measured in docs/estimators.md."""

LOAD_CORRELATION_TIME_OBSERVED = 30.0
"""[s] the load model's time constant along well-observed load directions (those whose static
gain is far above :attr:`LoadAugmentation.weak_gain`; :meth:`LoadAugmentation.leak_matrix`).
Steady-state bias of a constant load there: ``a / (a + k)`` with ``a = 1 / 30 s`` and ``k``
the rate at which the readings correct the load (at least the SDRE's decay shift on the load
there, :data:`~tendoscope.setups.observers.SDRE_LOAD_ALPHA` = 10/s with more readings than
load components; else no shift, and ``k`` is set by the weight
:data:`SDRE_LOAD_NOISE_FEW_READINGS`, 0.2-0.5/s on the shipped example: 6-14 %; far more for
the filters): 0.3 % to 14 %. It is kept finite (not
infinite) as a mild prior against phantom loads from the model's own tendon-length error
(the shipped example, no load, with the former shift ``alpha`` on a one-tendon load: 3.3 mm with
it, 5.3 mm without any decay along observed directions)."""

LOAD_SHIFT_GAIN = 4.0
"""The SDRE applies its decay shift on the load (``alpha``, or
:data:`~tendoscope.setups.observers.SDRE_LOAD_ALPHA`: ``SDREObserver.load_alpha``) to a
load direction in proportion to
``psi = s^4 / (1 + s^4)``, ``s = sigma / (LOAD_SHIFT_GAIN * weak_gain)`` (``sigma`` its static gain):
fully where the tendons see it well (20 % of the rest gain and above), not at all where they
barely do (there a shifted mode would be unstable and almost unobservable: 300 Riccati failures on
the shipped example with a shift in every direction but the unobservable ones)."""

FILTER_LOAD_SEEN_RATIO = 0.2
"""The EKF's and UKF's load prior (:meth:`LoadAugmentation.filter_prior`) treats a load
direction as barely seen where its static gain is below this fraction of the best-seen
direction's at the same state (weight ``1 - psi``, :meth:`LoadAugmentation._seen`): the same
20 % at which the SDRE's shift switches off (:data:`LOAD_SHIFT_GAIN` x
:data:`LOAD_OBSERVABILITY_RTOL`), taken relative to the state's best direction because what
harms is a load estimate moved from a direction the readings see to one they see far less
(the rotating input of the circle run; with one component there is no such other direction
and the prior leaves it alone). On ``paper3_circle`` the two gains are 21 and 2-3 mm/N at
7 N (ratio 0.1-0.16), on ``load_step`` 0.65-1. EKF ``--load tip`` mean tip error on
``paper3_circle`` / ``load_step`` at 0.2 / 0.3: 4.66 / 4.54, 3.89 / 3.99 mm."""

FILTER_LOAD_MEMORY = 3.0
"""How long the EKF and UKF keep a load estimate along a direction the tendons barely see
(:meth:`LoadAugmentation.filter_prior`), in time constants ``1 / k`` of the rate ``k`` at
which the readings take up a load along the best-seen direction at the same state
(``k = q_w sigma_1 / sqrt(r)``: intensity ``q_w``, static gain ``sigma_1``, the tendon
readings' noise density ``r = R h``): the estimate there decays at ``k / 3``, so it is
forgotten in about the time (three time constants, 95 %) the readings took to establish it
where they saw it. Why it must be forgotten: on the three-tendon circle run the rotating input
turns the direction the readings saw (a force across the bending plane, 21 mm/N at 7 N) into
the one they barely see (in the bending plane, nearly along the bent tip: 2-3 mm/N, 1/20 of
the rest gain, but 50-85 mm of tip per N) a quarter turn later; the phantom load taken up from
the model's tendon-length error (about 4 mm there) while it was seen then stayed and bent the
estimated shape where no reading could correct it (docs/estimators.md, "Load directions the
readings barely see"). Measured, EKF ``--load tip``, mean tip error on ``paper3_circle`` /
``load_step`` for a decay of ``k`` / ``k / 3`` (switch at 20 % of the rest gain): 4.95 / 4.50,
4.03 / 3.91 mm (6.79 / 3.86 mm without the filter prior, 4.80 / 22.40 mm without ``--load``).
With one estimated component there is no other direction and nothing changes
(:data:`FILTER_LOAD_SEEN_RATIO`)."""

FILTER_LOAD_PRIOR_SKIP = 0.99
"""Where every load direction's weight ``psi`` (:meth:`LoadAugmentation._seen`) is above this,
:meth:`LoadAugmentation.filter_prior` changes nothing (a change of at most 1 % of the noise
and of ``k / FILTER_LOAD_MEMORY``) and costs nothing: one component (``psi`` = 0.998), the
rest state, and the load-step run (gain ratio 0.65-1)."""

LOAD_STATUS_ESTIMATED = "estimated"
LOAD_STATUS_UNOBSERVABLE = "unobservable"   # held at zero, see the module docstring

_AXES = "xyz"


def spare_readings(load, ny: int) -> bool:
    """Whether ``load`` is a :class:`LoadAugmentation` whose components the ``ny`` readings
    outnumber (``ny > n_w``): then a load is not the only explanation of every reading. The
    one rule behind the load prior of the SDRE (weight and shift) and of the filters
    (:func:`filter_load_noise`)."""
    return isinstance(load, LoadAugmentation) and int(ny) > load.n_w


def filter_load_noise(load: LoadAugmentation, ny: int) -> float:
    """[N/sqrt(s)] the Kalman filters' default load intensity for ``load`` read through ``ny``
    outputs: :data:`FILTER_LOAD_NOISE` where the readings outnumber the estimated components
    (:func:`spare_readings`), else :data:`FILTER_LOAD_NOISE_FEW_READINGS`."""
    return FILTER_LOAD_NOISE if spare_readings(load, ny) else FILTER_LOAD_NOISE_FEW_READINGS


def parse_load_spec(text: str, L: float) -> float:
    """Arc length [m] of ``--load tip`` (``L``) or ``--load X=0.2``."""
    s = str(text).strip()
    if s == "tip":
        return float(L)
    k, sep, v = s.partition("=")
    if not sep or k.strip() != "X":
        raise InputError("load", text, "'tip' or 'X=<arc length [m]>'")
    X = check_finite("load.X", v.strip(), nonneg=True, unit="m")
    if X > L * (1 + 1e-12):
        raise InputError("load.X", X, f"an arc length in [0, L = {L} m]")
    return float(X)


@dataclass
class LoadEstimate:
    """The estimated load at one time: ``values`` (n_w,) in the units of :attr:`labels`
    (N for ``F*``, N*m for ``M*``, spatial frame), ``status`` per component
    (``"estimated"`` or ``"unobservable"`` = held at zero) and ``labels``
    (e.g. ``"Fx@0.25m"``)."""

    values: np.ndarray
    status: list
    labels: list

    def force(self, point: int = 0) -> np.ndarray:
        """Force [N] (3,), spatial frame, at the ``point``-th load point."""
        i = [j for j, lab in enumerate(self.labels) if lab[0] == "F"][3 * point:3 * point + 3]
        return self.values[i]


class LoadAugmentation:
    """Augments a model's state with unknown point loads.

    Parameters
    ----------
    model : GVSModel
        The observer's model (its own loads stay the known loads).
    points : sequence of float
        Arc lengths [m] of the unknown loads (default: the tip, ``L``).
    moment : bool
        Also estimate a moment [N*m] at each point (default: forces only).
    load_noise : float, optional
        Random-walk intensity [N/sqrt(s)] of each force component (moments: times ``L``);
        default: the estimator's (:data:`FILTER_LOAD_NOISE`, :data:`SDRE_LOAD_NOISE`).
    components : sequence of str, optional
        Labels of the components to estimate (default: the observable ones, chosen by
        :func:`select_components` at ``x_ref``); e.g. ``["Fz@0.25m"]``.
    x_ref : array, optional
        Reference state for the selection (default the rest state, zeros).
    """

    def __init__(self, model: GVSModel, points=None, moment: bool = False,
                 load_noise: float | None = None, components=None, x_ref=None):
        self.model = model
        L = model.L
        pts = [L] if points is None else [check_finite("load.X", X, nonneg=True, unit="m") for X in points]
        if not pts:
            raise InputError("load.points", pts, "at least one arc length [m]")
        for X in pts:
            if X > L * (1 + 1e-12):
                raise InputError("load.X", X, f"an arc length in [0, L = {L} m]")
        self.load_noise = None if load_noise is None else check_finite("load_noise", load_noise, positive=True,
                                                                        unit="N/sqrt(s)")
        self.points = tuple(float(X) for X in pts)
        unit, labels, scale = [], [], []
        for X in self.points:
            for i in range(3):
                e = [0.0, 0.0, 0.0]
                e[i] = 1.0
                unit.append(PointLoad(X, force=tuple(e)))
                labels.append(f"F{_AXES[i]}@{X:g}m")
                scale.append(1.0)
            if moment:
                for i in range(3):
                    e = [0.0, 0.0, 0.0]
                    e[i] = 1.0
                    unit.append(PointLoad(X, moment=tuple(e)))
                    labels.append(f"M{_AXES[i]}@{X:g}m")
                    scale.append(L)
        self.labels = labels
        self.n_all = len(labels)
        known = model.loads
        # the observer's model with one unit point load per load component appended
        self.load_model = GVSModel(model.robot, model.basis, Loads(known.gravity, known.points + tuple(unit)),
                                   n_gauss=model.n_gauss)
        self.n = model.n
        self.n_a = model.n_a
        self.n_e = model.n_e
        self._scale = np.asarray(scale)
        x_ref = np.zeros(2 * model.n) if x_ref is None else np.asarray(x_ref, dtype=float)
        if components is None:
            keep = select_components(self, x_ref)
        else:
            comps = list(components)
            bad = [c for c in comps if c not in labels]
            if bad or not comps:
                raise InputError("load.components", comps, "labels among " + ", ".join(labels))
            keep = [labels.index(c) for c in comps]
        self.keep = np.array(sorted(keep), dtype=np.int64)
        self.n_w = len(self.keep)
        self.status = [LOAD_STATUS_ESTIMATED if j in set(self.keep.tolist()) else LOAD_STATUS_UNOBSERVABLE
                       for j in range(self.n_all)]
        #: [1/s] largest decay rate of the load model, ``1 / tau`` (:data:`LOAD_CORRELATION_TIME`),
        #: applied only along weakly observable load directions (:meth:`leak_matrix`)
        self.leak = 1.0 / LOAD_CORRELATION_TIME
        O = self.output_map(x_ref)[:, self.keep] * self.scale[None, :]
        #: [m per force-equivalent unit] the static gain below which a load direction counts
        #: as weak: LOAD_OBSERVABILITY_RTOL times the strongest column at ``x_ref``
        self._last_svd = (np.zeros(self.n_w), np.eye(self.n_w))   # of the last sdc() call
        self.weak_gain = LOAD_OBSERVABILITY_RTOL * (float(np.linalg.norm(O, axis=0).max()) if O.size else 0.0)

    # ------------------------------------------------------------------ state

    @property
    def nx(self) -> int:
        """Size of the augmented state ``[q, qdot, w]``."""
        return 2 * self.n + self.n_w

    @property
    def scale(self) -> np.ndarray:
        """Unit scale of the estimated components: 1 for forces [N], ``L`` for moments
        [N*m] (a moment ``F L`` acts like a force ``F`` at the end of the rod)."""
        return self._scale[self.keep]

    def noise(self, default: float) -> np.ndarray:
        """Random-walk intensities [N/sqrt(s) or N*m/sqrt(s)] of the estimated components
        (``load_noise``, or ``default`` when it was not given)."""
        v = default if self.load_noise is None else self.load_noise
        return v * self._scale[self.keep]

    def full_load(self, w) -> np.ndarray:
        """All ``n_all`` components from the estimated ones (unobservable held at zero)."""
        out = np.zeros(self.n_all)
        out[self.keep] = w
        return out

    def estimate(self, w) -> LoadEstimate:
        return LoadEstimate(self.full_load(w), list(self.status), list(self.labels))

    def u_e(self, u_e, w) -> np.ndarray:
        """External-load scales of :attr:`load_model`: the known ones then the load."""
        return np.concatenate([self.model.check_u_e(u_e), self.full_load(w)])

    # ------------------------------------------------------------------ SDC

    def sdc(self, x, u_a=None, u_e=None, *, checked: bool = True, measurement=None) -> SDC:
        """SDC form of the augmented state ``x = [q, qdot, w]`` (module docstring): the
        load columns of ``B`` move into ``A``; ``u`` stays ``[u_a; u_e]`` (known loads).
        ``checked=False``: the arguments are already validated float64 vectors of the right
        sizes (an estimator's own state and its checked sample), as for
        :func:`~tendoscope.estimation.sdc.sdc_unchecked`. ``measurement`` (a
        :class:`~tendoscope.model.measurement.Measurement` of :attr:`model`; default the
        tendon lengths) gives the output rows (it reads ``[q, qdot]`` only)."""
        n2 = 2 * self.n
        if checked:
            x = check_vector("x", x, self.nx, "augmented state [q, qdot, w] (" + ", ".join(
                self.labels[j] for j in self.keep) + ")")
            ua = np.zeros(self.n_a) if u_a is None else self.model.check_u_a(u_a)
            ue = self.model.check_u_e(u_e)
            s = sdc_form(self.load_model, x[:n2], ua, self.u_e(ue, x[n2:]))
        else:
            ua, ue = u_a, u_e
            s = sdc_unchecked(self.load_model, x[:n2], ua,
                              np.concatenate([ue, self.full_load(x[n2:])]))
        nu = self.n_a + self.n_e
        N = self.nx
        A = np.zeros((N, N))
        A[:n2, :n2] = s.A
        A[:n2, n2:] = s.B[:, nu + self.keep]
        Cx, z = (s.C, s.z) if measurement is None else measurement.sdc(x[:n2])
        A[n2:, n2:] = -self._leak_from(s.A, A[:n2, n2:], Cx)
        B = np.zeros((N, nu))
        B[:n2] = s.B[:, :nu]
        C = np.zeros((Cx.shape[0], N))
        C[:, :n2] = Cx
        if measurement is not None and getattr(measurement, "has_load_terms", False):
            C[:, n2:] = self.measurement_load_terms(measurement, x)[2][:, self.keep]   # h += dH_w w
        return SDC(A, B, C, z, np.concatenate([ua, ue]))

    def measurement_load_terms(self, measurement, x):
        """``(dh, dH_q, dH_w)`` of ``measurement`` (of :attr:`model`) for the load at the
        augmented state ``x`` (:meth:`~tendoscope.model.measurement.MeasurementBase.load_terms`;
        ``dH_w`` over all :attr:`n_all` components, ``None`` for a sensor that does not
        read the load)."""
        n2 = 2 * self.n
        return measurement.load_terms(x[:n2], self.load_model, len(self.model.loads.points),
                                      self.full_load(x[n2:]))

    def leak_matrix(self, x, u_e=None) -> np.ndarray:
        """Decay matrix ``Lambda(x)`` (n_w, n_w) [1/s] of the load model ``w' = -Lambda w +
        noise`` at the augmented state ``x`` (detectability-aware): ``leak * V diag(phi) V^T``
        over the right singular directions ``v`` of the static load-to-output map ``O_w(x)``
        (module docstring; per force-equivalent unit) with singular values ``sigma``,
        ``phi = f + (1 - f) / (1 + (sigma / weak_gain)^2)``, ``f = tau / tau_observed``
        (:data:`LOAD_CORRELATION_TIME`, :data:`LOAD_CORRELATION_TIME_OBSERVED`). A direction
        the tendons barely see decays at ``1 / tau`` = 0.1/s (detectable, variance bounded); one
        they see well (``sigma`` of order the rest gain, 20 times ``weak_gain``) at
        ``1 / tau_observed``, so that a constant load there is recovered within about 3 %."""
        n2 = 2 * self.n
        ue = self.model.system.default_u_e if u_e is None else np.asarray(u_e, dtype=float)
        s = sdc_form(self.load_model, np.asarray(x, dtype=float)[:n2], None, self.u_e(ue, np.asarray(x)[n2:]))
        G = s.B[:, self.n_a + self.n_e + self.keep]
        return self._leak_from(s.A, G, s.C)

    def _leak_from(self, A, G, C):
        """:meth:`leak_matrix` from the SDC blocks ``A`` (2n, 2n), ``G`` (2n, n_w) (load columns)
        and ``C`` (n_y, 2n) at the state."""
        nw = self.n_w
        if nw == 0:
            return np.zeros((0, 0))
        try:
            O = -C @ np.linalg.solve(A, G) * self.scale[None, :]
        except np.linalg.LinAlgError:
            self._last_svd = (np.zeros(nw), np.eye(nw))
            return self.leak * np.eye(nw)
        if not np.all(np.isfinite(O)) or self.weak_gain <= 0.0:
            self._last_svd = (np.zeros(nw), np.eye(nw))
            return self.leak * np.eye(nw)
        _, sv, Vt = np.linalg.svd(O, full_matrices=True)
        sig = np.zeros(nw)
        sig[:sv.size] = sv
        self._last_svd = (sig, Vt)
        fl = LOAD_CORRELATION_TIME / LOAD_CORRELATION_TIME_OBSERVED
        phi = fl + (1.0 - fl) / (1.0 + (sig / self.weak_gain) ** 2)
        return self.leak * (Vt.T * phi) @ Vt

    def _seen(self):
        """``(psi, sigma, Vt)`` at the state of the last :meth:`sdc` call (or decay matrix):
        the weight ``psi = s^4 / (1 + s^4)``, ``s = sigma / (FILTER_LOAD_SEEN_RATIO
        sigma_1)``, of each right singular direction (rows of ``Vt``, force-equivalent units)
        of the static load-to-output map with singular value ``sigma`` (``sigma_1`` the
        largest): 1 where the tendons see the direction about as well as the best-seen one,
        0 where they see it far less. With one component ``psi`` is 1 (``s = 5``: 0.998)."""
        sig, Vt = self._last_svd
        ref = FILTER_LOAD_SEEN_RATIO * float(sig[0]) if sig.size else 0.0
        s4 = (sig / ref) ** 4 if ref > 0.0 else np.zeros_like(sig)
        return s4 / (1.0 + s4), sig, Vt

    def weak_projector(self, gain: float = LOAD_SHIFT_GAIN) -> np.ndarray:
        """``V diag(1 - psi) V^T`` (n_w, n_w) at the state of the last :meth:`sdc` call: 1 along
        load directions the tendons barely see, 0 along well-observed ones
        (``psi`` switches at ``gain * weak_gain``, default :data:`LOAD_SHIFT_GAIN`); the SDRE
        keeps its ``alpha`` shift off the weak part."""
        sig, Vt = self._last_svd
        s4 = (sig / (gain * self.weak_gain)) ** 4 if self.weak_gain > 0 else np.zeros_like(sig)
        return (Vt.T * (1.0 / (1.0 + s4))) @ Vt

    def filter_prior(self, Qw, r: float | None):
        """The Kalman filters' load prior at the state of the last decay matrix
        (:meth:`_leak_from`): ``(D, Lambda_f)`` (n_w, n_w), physical units, for the load block
        ``Qw`` [N^2/s] of their noise density and the tendon readings' noise density ``r``
        [m^2 s] (``R h``; ``None``: no tendon readings). Over the singular directions of the
        static load-to-output map (:meth:`_seen`: weight ``psi``, 1 where seen, 0 where
        barely seen):

        - ``D = S V diag(sqrt(psi)) V^T S^-1`` (``S = diag(scale)``): the noise density
          becomes ``D Qw D^T``, so no new load freedom enters along a direction the readings
          cannot tell from the model's own tendon-length error;
        - ``Lambda_f = S V diag((1 - psi) k / FILTER_LOAD_MEMORY) V^T S^-1``: an extra decay
          there, ``k = q_w sigma_1 / sqrt(r)`` the rate at which the readings take up a load
          along the best-seen direction (``q_w`` the intensity along it), so that an
          estimate made while a direction was seen is forgotten once the state turns it weak
          (:data:`FILTER_LOAD_MEMORY`).

        Both are identities / zero along well-seen directions (the load step keeps its
        speed); ``None`` where every direction is seen alike (``psi`` above
        :data:`FILTER_LOAD_PRIOR_SKIP`: one component, the rest state, ``load_step``), and
        nothing changes."""
        nw = self.n_w
        psi, sig, Vt = self._seen()
        if nw == 0 or float(psi.min()) > FILTER_LOAD_PRIOR_SKIP:
            return None
        sc = self.scale
        D = sc[:, None] * ((Vt.T * np.sqrt(psi)) @ Vt) / sc[None, :]
        lam = np.zeros((nw, nw))
        if r is not None and r > 0.0 and nw and sig[0] > 0.0:
            v = Vt[0] / sc
            k = float(np.sqrt(max(float(v @ Qw @ v), 0.0))) * float(sig[0]) / float(np.sqrt(r))
            lam = sc[:, None] * ((Vt.T * ((1.0 - psi) * k / FILTER_LOAD_MEMORY)) @ Vt) / sc[None, :]
        return D, lam

    def output_map(self, x=None, u_e=None) -> np.ndarray:
        """Static load-to-output map ``O_w = -C A^-1 G`` (n_a, n_all) [m per N or N*m] at
        state ``x = [q, qdot]`` (default rest), all components."""
        n2 = 2 * self.n
        x = np.zeros(n2) if x is None else np.asarray(x, dtype=float)[:n2]
        ue = self.model.system.default_u_e if u_e is None else np.asarray(u_e, dtype=float)
        s = sdc_form(self.load_model, x, None, np.concatenate([ue, np.zeros(self.n_all)]))
        G = s.B[:, self.n_a + self.n_e:]
        return -s.C @ np.linalg.solve(s.A, G)


def select_components(aug: LoadAugmentation, x_ref=None) -> list[int]:
    """Indices of the observable load components at ``x_ref`` (module docstring)."""
    O = aug.output_map(x_ref) * aug._scale[None, :]   # per force-equivalent unit (moments x L)
    norms = np.linalg.norm(O, axis=0)
    top = float(norms.max()) if norms.size else 0.0
    keep: list[int] = []
    if top == 0.0:
        return keep
    for j in np.argsort(-norms, kind="stable"):
        j = int(j)
        v = O[:, j]
        if keep:
            Qb, _ = np.linalg.qr(O[:, keep])
            v = v - Qb @ (Qb.T @ v)
        if np.linalg.norm(v) > LOAD_OBSERVABILITY_RTOL * top and len(keep) < aug.n_a:
            keep.append(j)
    return sorted(keep)


def load_observability(model: GVSModel, x=None, points=None, moment: bool = False) -> dict:
    """Which load components are observable at state ``x`` (default rest): a dict with
    ``labels``, ``observable`` (bool per component), ``rank`` of ``O_w`` and its singular
    values [m per unit load]."""
    aug = LoadAugmentation(model, points, moment)
    x = np.zeros(2 * model.n) if x is None else np.asarray(x, dtype=float)
    keep = set(select_components(aug, x))
    O = aug.output_map(x)
    sv = np.linalg.svd(O, compute_uv=False)
    rank = int(np.sum(sv > LOAD_OBSERVABILITY_RTOL * max(float(sv.max()) if sv.size else 0.0, 1e-300)))
    return {"labels": aug.labels, "observable": [j in keep for j in range(aug.n_all)],
            "rank": rank, "singular_values": sv.tolist()}
