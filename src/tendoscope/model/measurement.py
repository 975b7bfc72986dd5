"""The measurement seam: what a sensor reads from the state ``x = [q; qdot]`` (``model.measurement``).

A :class:`Measurement` is bound to one :class:`~tendoscope.model.gvs.GVSModel` and gives

``h(x)``
    the predicted reading (ny,) in the sensor's physical units;
``H(x)``
    its exact Jacobian ``dh/dx`` (ny, 2n) (the Kalman filters' output matrix);
``sdc(x)``
    a state-dependent factorisation ``h(x) = C(x) x + z(x)`` (the SDRE's output matrix;
    default ``C = H``, ``z = h - H x``);
``ny``, ``labels``, ``units``, ``std``, ``columns``
    the number of outputs, a label and a unit per output, the noise standard deviation per
    output in the same units, and the recording columns the readings come from (one per output).

:class:`TendonLengths` is the paper's output ``y = y_a(q)`` (eq. 12) and the default of every
observer; :class:`Stack` composes several measurements into one (its outputs are the parts'
outputs in order), so a second sensor is one new class plus its recording columns. The
system contract (:class:`~tendoscope.model.system.System`) carries one measurement; the
observers, the sample checks and the PBH test read it.

Example -- a tip-height sensor next to the tendon readings::

    class TipHeight(MeasurementBase):
        def __init__(self, model, std=1e-3):
            super().__init__(model, ("tip_z",), ("m",), std, ("tip_z",))
        def h(self, x):
            return self.model.tip(x[:self.model.n])[0][2:]
        def H(self, x):
            q = x[:self.model.n]
            R, _ = self.model.pose(q)
            J = self.model.jacobian(q)[-1]          # body Jacobian of the tip (6, n)
            out = np.zeros((1, 2 * self.model.n))
            out[0, :self.model.n] = (R[-1] @ J[3:])[2]
            return out

    system = model.system_with(Stack([TendonLengths(model), TipHeight(model)]))
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from tendoscope.errors import InputError

if TYPE_CHECKING:
    from tendoscope.model.gvs import GVSModel

TENDON_LENGTH_STD_M = 3e-4
"""[m] default noise standard deviation of a tendon-length reading as a sensor (encoder
quantisation and tendon slack of a bench pulley): the reference the SDRE weights other
sensors against (:func:`~tendoscope.estimation.sdre.default_R`). Against a reduced-order
model the readings are much further off (:data:`TENDON_MODEL_ERROR_M`)."""

TENDON_MODEL_ERROR_M = 2e-3
"""[m] default error of a tendon-length reading against the observer's reduced-order model
(basis truncation, the physics the model leaves out: rod friction, shear, the plant's own
discretisation), which the Kalman filters add in quadrature to the sensor noise where the
readings' noise against the model is not declared (:func:`filter_std`). Measured as the RMS
residual of the recorded readings against ``y_a(q)`` at the TRUE shape (``q`` of the default
observer basis fitted to the ground-truth markers and tip), on independent PyElastica
recordings: the shipped example 2.1 mm, ``prototype_random`` 1.1 mm, ``paper3_circle`` 2.5 mm
(per tendon 2.3-2.8), and the CRL development runs 1.7-3.0 mm (2.5 mm pooled,
:data:`tendoscope.setups.crl.CRL_TENDON_STD`); their RMS is 2.1 mm. The EKF's NIS on the
PyElastica runs is 17-45 times its expectation with the sensor's 0.3 mm alone and 0.9-1.5
times it with 2 mm; the mean tip error moves by at most 11 % between 2 and 3 mm, and the
value is chosen over all runs, not at one run's optimum (docs/estimators.md, "Default
noises", ``benchmarks/filter_noise.py``)."""


@runtime_checkable
class Measurement(Protocol):
    """What a sensor provides (see the module docstring for units and shapes)."""

    model: GVSModel
    ny: int
    labels: tuple[str, ...]
    units: tuple[str, ...]
    std: np.ndarray
    columns: tuple[str, ...]

    def h(self, x: np.ndarray) -> np.ndarray:
        ...

    def H(self, x: np.ndarray) -> np.ndarray:
        ...

    def sdc(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ...


class MeasurementBase:
    """Shared bookkeeping of a measurement of ``model``: ``labels``, ``units``, ``std``
    (a number or one per output, > 0, in the outputs' units) and recording ``columns``
    (default the labels). Subclasses define :meth:`h` and :meth:`H`; :meth:`sdc` defaults
    to ``C = H``, ``z = h - H x``."""

    def __init__(self, model: GVSModel, labels: Sequence[str], units: Sequence[str], std,
                 columns: Sequence[str] | None = None):
        self.model = model
        self.labels = tuple(labels)
        self.units = tuple(units)
        self.ny = len(self.labels)
        if len(self.units) != self.ny:
            raise InputError("measurement.units", self.units, f"{self.ny} units, one per output")
        s = np.broadcast_to(np.asarray(std, dtype=float), (self.ny,)).copy()
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise InputError("measurement.std", s.tolist(),
                             "noise standard deviations > 0 in the outputs' units")
        self.std = s
        self.columns = self.labels if columns is None else tuple(columns)
        if len(self.columns) != self.ny:
            raise InputError("measurement.columns", self.columns, f"{self.ny} recording columns")

    def h(self, x):  # pragma: no cover - abstract
        raise NotImplementedError

    def H(self, x):  # pragma: no cover - abstract
        raise NotImplementedError

    def sdc(self, x):
        """``(C (ny, 2n), z (ny,))`` with ``h(x) = C x + z``: ``C = H(x)`` by default."""
        C = self.H(x)
        return C, self.h(x) - C @ x

    def set_input(self, u_a, u_e=None):
        """The current input (actuator forces ``u_a`` [N], load scales ``u_e``), given by the
        observers before each sample; a sensor whose reading depends on it (the base
        wrench: tendon feed-through, inertia) keeps it. Default: ignored."""

    #: whether the readings depend on unknown point loads (:meth:`load_terms`)
    has_load_terms = False

    def load_terms(self, x, load_model, first: int, scales):
        """The readings' dependence on estimated point loads, or ``None`` when they have
        none (the default). ``load_model``: the model with the unit load points appended to
        this model's known ones (from index ``first`` of ``load_model.loads.points``),
        ``scales`` their current values (one per appended point load). Returns ``(dh (ny,),
        dH_q (ny, n), dH_w (ny, n_w))``: the term added to :meth:`h` at ``x`` (linear in the
        scales), its derivative in ``q`` and its derivative in each scale."""
        return None

    def describe(self) -> str:
        return ", ".join(f"{a} [{u}]" for a, u in zip(self.labels, self.units, strict=True))


class TendonLengths(MeasurementBase):
    """Tendon length changes ``y_a(q)`` (n_a,) [m] (paper eq. 12), recording columns
    ``y1 .. yn``. ``H = [dy_a/dq, 0]`` exactly (``Ba^T`` for continuous and frictionless disk
    tendons, the chord-length gradient for disk tendons with capstan friction); the SDC
    factorisation is the paper's ``C = [Ba^T, 0]``, ``z = z_a``.

    ``std`` [m]: the readings' noise; ``None`` (default) :data:`TENDON_LENGTH_STD_M`, the
    sensor alone, not declared against the model (:attr:`declared` False: the Kalman filters
    then add :data:`TENDON_MODEL_ERROR_M`, :func:`filter_std`)."""

    def __init__(self, model: GVSModel, std=None):
        na = model.n_a
        #: whether ``std`` was given (the readings' noise against the model, as declared)
        self.declared = std is not None
        super().__init__(model, tuple(f"y{k + 1}" for k in range(na)), ("m",) * na,
                         TENDON_LENGTH_STD_M if std is None else std)

    def h(self, x):
        return self.model.tendons(x[:self.model.n])[1]

    def H(self, x):
        n = self.model.n
        out = np.zeros((self.ny, 2 * n))
        out[:, :n] = self.model.tendon_length_jacobian(x[:n])
        return out

    def sdc(self, x):
        n = self.model.n
        q = x[:n]
        Ba, ya = self.model.tendons(q)
        C = np.zeros((self.ny, 2 * n))
        C[:, :n] = Ba.T
        return C, ya - Ba.T @ q


class Stack(MeasurementBase):
    """Several measurements of one model as one: outputs, labels, units, noise and
    columns concatenated in the order given (a :class:`Stack` among the parts is flattened
    into its own parts, so :attr:`parts` never nests)."""

    def __init__(self, parts: Sequence[Measurement]):
        parts = tuple(q for p in parts for q in (p.parts if isinstance(p, Stack) else (p,)))
        if not parts:
            raise InputError("measurement", "[]", "at least one measurement")
        model = parts[0].model
        for i, p in enumerate(parts):
            if not isinstance(p, Measurement):
                raise InputError(f"measurement[{i}]", type(p).__name__,
                                 "a Measurement (h, H, sdc, ny, labels, units, std, columns)")
            if p.model is not model:
                raise InputError(f"measurement[{i}]", "another model", "measurements of one model")
        self.parts = parts
        super().__init__(model, [a for p in parts for a in p.labels],
                         [u for p in parts for u in p.units],
                         np.concatenate([p.std for p in parts]),
                         [c for p in parts for c in p.columns])

    def set_input(self, u_a, u_e=None):
        for p in self.parts:
            f = getattr(p, "set_input", None)
            if f is not None:
                f(u_a, u_e)

    @property
    def has_load_terms(self):
        return any(getattr(p, "has_load_terms", False) for p in self.parts)

    def load_terms(self, x, load_model, first, scales):
        if not self.has_load_terms:
            return None
        n, k = self.model.n, len(scales)
        rows = []
        for p in self.parts:
            t = p.load_terms(x, load_model, first, scales) if getattr(p, "has_load_terms", False) else None
            rows.append((np.zeros(p.ny), np.zeros((p.ny, n)), np.zeros((p.ny, k))) if t is None else t)
        return tuple(np.concatenate([r[i] for r in rows], axis=0) for i in range(3))

    def h(self, x):
        return np.concatenate([p.h(x) for p in self.parts])

    def H(self, x):
        return np.concatenate([p.H(x) for p in self.parts], axis=0)

    def sdc(self, x):
        Cz = [p.sdc(x) for p in self.parts]
        return np.concatenate([c for c, _ in Cz], axis=0), np.concatenate([z for _, z in Cz])


def is_tendon_lengths(m: Measurement) -> bool:
    """Whether ``m`` is exactly the paper's output (a plain :class:`TendonLengths`): the
    fused kernels then give its SDC rows directly."""
    return type(m) is TendonLengths


def filter_std(m: Measurement) -> np.ndarray:
    """The Kalman filters' default noise standard deviation of each output of ``m`` (ny,), in
    the outputs' units: ``m.std``, except that the readings of a :class:`TendonLengths` whose
    noise is not declared (:attr:`TendonLengths.declared` False, also inside a :class:`Stack`)
    get :data:`TENDON_MODEL_ERROR_M` added in quadrature, ``hypot(std, TENDON_MODEL_ERROR_M)``
    (about 2.0 mm with the default sensor noise): the filters weigh the readings against the
    model, and its error on tendon lengths, not the encoder, sets that noise. A declared noise
    (``# tendon_std:``, ``--tendon-std``, ``TendonLengths(model, std)``) is the readings'
    noise against the model already and is taken as given."""
    std = np.array(m.std, dtype=float)
    k = 0
    for p in (m.parts if isinstance(m, Stack) else (m,)):
        if isinstance(p, TendonLengths) and not p.declared:
            std[k:k + p.ny] = np.hypot(std[k:k + p.ny], TENDON_MODEL_ERROR_M)
        k += p.ny
    return std


def tendon_length_rows(m: Measurement) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, tendon)``: the outputs of ``m`` that are tendon length changes (a
    :class:`TendonLengths`, also inside a :class:`Stack`) and the tendon index of each."""
    rows, tendon, k = [], [], 0
    for p in (m.parts if isinstance(m, Stack) else (m,)):
        if isinstance(p, TendonLengths):
            rows.extend(range(k, k + p.ny))
            tendon.extend(range(p.ny))
        k += p.ny
    return np.array(rows, dtype=int), np.array(tendon, dtype=int)


def tendon_channels(m: Measurement) -> np.ndarray | None:
    """Output indices ``(n_a,)`` of the tendon-length readings ``y1 .. yn`` in ``m`` (a
    :class:`TendonLengths`, or the first one inside a :class:`Stack`); ``None`` if ``m`` has
    none. The estimators drop a slack tendon's channel for that sample through it."""
    if isinstance(m, TendonLengths):
        return np.arange(m.ny)
    if isinstance(m, Stack):
        off = 0
        for p in m.parts:
            sub = tendon_channels(p)
            if sub is not None:
                return off + sub
            off += p.ny
    return None
