"""Tendon hardware effects every estimator handles the same way (issue 18; docs/friction.md).

:class:`~tendoscope.estimation.base.Estimator` attaches these to every observer of a model
whose robot needs them, so that the SDRE, the EKF, the UKF and any registered estimator get
them from one place:

:class:`FrictionTracking`
    for hysteretic disk friction (:mod:`tendoscope.model.friction`): the observer carries the
    friction states ``s``; they are in the model (``DiskRouting.s``) during every evaluation of
    an update, and after the update they take the exact Dahl update of that interval's
    sliding: by default (:data:`FRICTION_DRIVER` ``"measured"``) the measured change of the
    tendon length (the sliding through the base hole) split over the disks in the ratio of the
    estimate's distal contractions; ``"estimated"``: the sliding of the estimate itself,
    ``L_i(q_hat_{k-1}) - L_i(q_hat_k)``.
:class:`ComplianceCorrection`
    for elastic tendons (``compliance`` [m/N] of a tendon, :func:`~tendoscope.model.tendons.tendon_compliance`):
    the encoder reads the motor side, ``y_motor = y_path(q) - c T``; the reading is turned
    back into the path reading ``y_path = y_motor + c T`` (``T = max(-u_a, 0)``) where the
    sample enters the observer.
:class:`LoadCellCorrection`
    for a load cell with a gain and an offset (``load_gain``, ``load_offset`` of a tendon):
    the readings are turned into tensions, ``T = (T_read - offset) / gain``, before anything
    else (the compliance correction uses the corrected tension).

Why the measured sliding drives the states (docs/friction.md, "Friction states in the
estimators"): driven by the estimate's own sliding the states feed back on themselves (a flip
changes ``Ba``, which moves the estimate, whose sliding flips them again one sample later: a
relay with a delay; per-sample sliding at 100 Hz exceeds the pre-sliding length). On plant data
with 7 reversals in 3 s they changed sign 196 times that way and 8 times driven by the
measurement. The encoder gives only the base hole's sliding, so the split over the disks uses
the estimate; the sign, which turns the states, is the bench's. The states are propagated
outside the observer's own state (not filtered): the Dahl update is not smooth at zero
sliding (no SDC factorisation, no useful Jacobian there), it is exact and bounded in [-1, 1].

Why the compliance is a correction of the readings and not an input feedthrough of the
measurement: ``c T`` is a known function of the input alone, so ``y - h(x) - c T`` equals
``(y + c T) - h(x)`` for every observer (SDRE, EKF, UKF, the sample checks and PBH test
alike); ``H``, the SDC rows and the measurement seam stay as they are. The load-cell noise
enters the corrected reading scaled by ``c`` (0.5 mm/N x 0.02 N = 10 um, far below the
encoder's 0.3 mm).
"""

from __future__ import annotations

import numpy as np

from tendoscope.model.friction import FrictionStates, observer_step

FRICTION_DRIVER = "measured"
"""What drives the friction states of an observer by default (docs/friction.md, "Friction
states in the estimators")."""

RATIO_MIN_CONTRACTION = 1e-4
"""[m] below this estimated tendon length change the measured sliding is split over the
disks by the straight rod's distal lengths instead of the estimate's contractions."""


FRICTION_DRIVERS = ("measured", "estimated")


class FrictionTracking:
    """The friction states an observer of ``model`` carries (``None`` from :meth:`of` when
    the model has no hysteretic tendon). ``states``: the :class:`FrictionStates`; ``driver``
    (one of :data:`FRICTION_DRIVERS`): what drives the sliding (module docstring)."""

    def __init__(self, model, measurement=None, driver="estimated"):
        from tendoscope.errors import InputError
        from tendoscope.model.measurement import tendon_length_rows

        if driver not in FRICTION_DRIVERS:
            raise InputError("friction_driver", driver, "one of " + ", ".join(FRICTION_DRIVERS))
        self.model = model
        self.states = FrictionStates(model)
        rows, tendon = tendon_length_rows(measurement) if measurement is not None else ((), ())
        # the reading row of each hysteretic tendon (measured driver), if it is read
        col_row = {int(c): int(r) for r, c in zip(rows, tendon, strict=True)}
        self.rows = [col_row.get(c) for c in self.states.columns]
        self.driver = driver if all(r is not None for r in self.rows) else "estimated"
        self.L0 = self.distal(np.zeros(model.n))   # distal lengths of the straight rod [m]
        # the arguments of the compiled step (tendoscope.model.friction.observer_step)
        self._rows = np.array([-1 if r is None else r for r in self.rows], dtype=np.int64)
        self._pack = self.states.step_arguments() + (self.L0, self._rows, RATIO_MIN_CONTRACTION,
                                                      self.states.delta, self.driver != "estimated")
        self._Lbuf = np.empty(self.states.n)
        self.reset()

    @classmethod
    def of(cls, model, measurement=None, driver=None):
        tr = cls(model, measurement, FRICTION_DRIVER if driver is None else driver)
        return tr if tr.states.n else None

    def reset(self) -> None:
        """States back to :data:`~tendoscope.model.friction.INITIAL_STATE`, no last sample."""
        self.states.reset()
        self.L = None
        self.y = None

    def distal(self, q) -> np.ndarray:
        """Distal lengths (n,) [m] at ``q`` (one pose evaluation, no Jacobian)."""
        self.pose = self.model.pose(q)
        return self.states.distal_at(*self.pose)

    def advance(self, q, y_path=None) -> None:
        """After an update to the estimate ``q`` with the (path) reading ``y_path`` of that
        sample: advance the states by the sliding since the last sample (nothing on the
        first, or when ``q`` is not finite). One compiled call
        (:func:`~tendoscope.model.friction.observer_step`: the node poses at ``q`` and the
        step); the numbers of :meth:`advance_reference`. The model's pose buffers hold the
        poses at ``q`` afterwards (as after ``model.pose(q)``)."""
        if self.y is None and self.L is None:      # the first sample: nothing to slide from
            q = np.asarray(q, dtype=float)
            if not np.all(np.isfinite(q)):
                return
            if self.driver == "estimated":
                self.L = self.distal(q)
            else:
                self.y = np.asarray(y_path, dtype=float)[self._rows]
            return
        st = self.states
        rt = st.routings
        buf = self._Lbuf                           # the distal lengths; stands in for the unused arrays
        if self.driver == "estimated":
            y, y_prev, L_prev = buf, buf, self.L
        else:
            y, y_prev, L_prev = np.asarray(y_path, dtype=float), self.y, buf
        stepped, s = observer_step(np.ascontiguousarray(q, dtype=float), *self._pack, y, y_prev, L_prev, buf,
                                   rt[0].s if len(rt) == 1 else st.get())
        if stepped:
            if len(rt) == 1:
                rt[0].s = s
            else:
                for dm, sl in zip(rt, st.slices, strict=True):
                    dm.s = s[sl]                   # views of this step's new array

    def advance_reference(self, q, y_path=None) -> None:
        """:meth:`advance` in NumPy, step by step (the reference the compiled step is tested
        against, ``tests/test_tendon_effects.py``; about 100 us per update against a few)."""
        q = np.asarray(q, dtype=float)
        if not np.all(np.isfinite(q)):
            return
        if self.driver == "estimated":
            L = self.distal(q)
            if self.L is not None:
                self.states.step(self.L, L)
            self.L = L
            return
        y = np.array([float(y_path[r]) for r in self.rows])
        if self.y is not None:
            # the measured change of the tendon length, split over the disks in the ratio of
            # the estimate's distal contractions (that of a straight rod near rest)
            L = self.distal(q)
            dL = np.empty(self.states.n)
            R, r = self.pose
            for k, sl in enumerate(self.states.slices):
                dm = self.states.routings[k]
                P = dm.contacts(R, r)[:2]                 # base hole, first disk
                tot = float(np.linalg.norm(P[1] - P[0])) + L[sl][0] - float(dm.rest_length)
                c = L[sl] - self.L0[sl]
                if abs(tot) > RATIO_MIN_CONTRACTION and np.all(c / tot >= 0):
                    ratio = np.clip(c / tot, 0.0, 1.0)
                else:
                    ratio = self.L0[sl] / float(self.states.routings[k].rest_length)
                dL[sl] = ratio * (y[k] - self.y[k])
            self.states.step(np.zeros(self.states.n), dL)
        self.y = y


class ComplianceCorrection:
    """Path readings from motor-side readings of elastic tendons: ``y[rows] += c T``.
    ``None`` from :meth:`of` when no tendon is elastic or no output is a tendon length."""

    def __init__(self, c, rows, tendon):
        self.c, self.rows, self.tendon = c, rows, tendon

    @classmethod
    def of(cls, model, measurement):
        from tendoscope.model.measurement import tendon_length_rows
        from tendoscope.model.tendons import tendon_compliance

        c = tendon_compliance(model.robot.tendons)
        rows, tendon = tendon_length_rows(measurement)
        if not np.any(c > 0) or len(rows) == 0:
            return None
        return cls(c, rows, tendon)

    def __call__(self, y, u_a) -> np.ndarray:
        """The path reading (a copy) of the motor-side reading ``y`` under ``u_a`` [N]."""
        y = np.array(y, dtype=float)
        T = np.maximum(-np.asarray(u_a, dtype=float), 0.0)
        y[self.rows] += self.c[self.tendon] * T[self.tendon]
        return y


def offset_force(d, gain):
    """The actuator-force change [N] that a change ``d`` [N] of a load cell's offset hides:
    the cell reads ``T_read = g T + o``, so ``u = (u_read + o) / g`` and an offset ``o + d``
    gives ``u + d / g`` (``d`` (n_a,) or (P, n_a), ``gain`` (n_a,)). The one place the drift
    state of :mod:`tendoscope.estimation.offset` takes its effect from."""
    return np.asarray(d) / gain


class LoadCellCorrection:
    """Tensions from load-cell readings with a gain and an offset per tendon
    (:func:`~tendoscope.model.tendons.load_cell`): the cell reads ``T_read = g T + o``, so the
    actuator force is ``u = (u_read + o) / g``. ``None`` from :meth:`of` for ideal cells."""

    def __init__(self, gain, offset):
        self.gain, self.offset = gain, offset

    @classmethod
    def of(cls, model):
        from tendoscope.model.tendons import load_cell

        g, o = load_cell(model.robot.tendons)
        return None if np.all(g == 1.0) and np.all(o == 0.0) else cls(g, o)

    def __call__(self, u_read) -> np.ndarray:
        """The actuator forces [N] of the readings ``u_read`` [N] (a new array)."""
        return (np.asarray(u_read, dtype=float) + self.offset) / self.gain
