"""The sensor set of an observer by name (``--sensors tendons,base-wrench,imu``).

:func:`parse_sensors` checks a comma-separated list against
:data:`~tendoscope.setups.sensors.SENSOR_NAMES`; :func:`sensor_measurement` builds the
:class:`~tendoscope.model.measurement.Measurement` of a model for it (a
:class:`~tendoscope.model.measurement.Stack` in the order given), with the default noises
of :mod:`tendoscope.setups.sensors` and the bench facts a recording declares in its
metadata (``# base_wrench_sign:``, ``# tension_feedthrough:``, ``# base_wrench_std:``,
``# tendon_std:``). The base sensor's offset is
estimated at rest from the recording's first readings
(:func:`~tendoscope.model.measurement_wrench.estimate_bias`) when a recording is given.
"""

from __future__ import annotations

import numpy as np

from tendoscope.errors import InputError
from tendoscope.model.measurement import Stack, TendonLengths
from tendoscope.model.measurement_imu import TipIMU
from tendoscope.model.measurement_wrench import BaseWrench, estimate_bias
from tendoscope.setups import sensors as S

__all__ = ["parse_sensors", "sensor_measurement", "sensor_columns", "is_tendons_only", "rest_state",
           "tendon_std", "declares_tendon_std"]


def parse_sensors(text) -> tuple[str, ...]:
    """``"tendons,base-wrench"`` (or a sequence of names) -> the tuple of names, checked:
    known (:data:`~tendoscope.setups.sensors.SENSOR_NAMES`), distinct, at least one."""
    names = [s.strip() for s in text.split(",")] if isinstance(text, str) else [str(s) for s in text]
    names = [s for s in names if s]
    bad = [s for s in names if s not in S.SENSOR_NAMES]
    if not names or bad or len(set(names)) != len(names):
        raise InputError("sensors", text, "distinct names from: " + ", ".join(S.SENSOR_NAMES))
    return tuple(names)


def is_tendons_only(names) -> bool:
    """Whether the sensor set is the paper's: the tendon readings alone."""
    return tuple(names) == ("tendons",)


def sensor_columns(names) -> tuple[str, ...]:
    """The recording / stream columns the sensors beyond the tendons read (``Fb_x..Mb_z``,
    ``imu_gx..imu_wz``), in order (empty for ``None`` or tendons only)."""
    if names is None:
        return ()
    from tendoscope.model.measurement_imu import IMU_COLUMNS
    from tendoscope.model.measurement_wrench import WRENCH_COLUMNS

    cols = {"base-wrench": WRENCH_COLUMNS, "imu": IMU_COLUMNS}
    return tuple(c for s in parse_sensors(names) for c in cols.get(s, ()))


def _meta_numbers(meta, key, sizes, what, ok=lambda f: True):
    """``# key:`` of the recording metadata ``meta`` as an array of comma-separated numbers
    (``None`` where absent), checked: a count in ``sizes``, all finite and ``ok``; otherwise a
    one-line InputError naming ``metadata key``, the value and ``what`` was expected."""
    v = meta.get(key)
    if v is None:
        return None
    try:
        f = np.array([float(c) for c in str(v).split(",")])
    except ValueError:
        raise InputError(f"metadata {key}", v, what) from None
    if f.size not in sizes or not np.all(np.isfinite(f)) or not np.all(ok(f)):
        raise InputError(f"metadata {key}", v, what)
    return f


def _feedthrough(meta, na):
    """``# tension_feedthrough:`` one fraction in [0, 1], or 6 x n_a numbers (row-major: the
    base wrench per unit tension, :class:`~tendoscope.model.measurement_wrench.BaseWrench`)."""
    what = f"a fraction in [0, 1] or {6 * na} numbers (6 rows of {na}, N/N and N m/N)"
    f = _meta_numbers(meta, "tension_feedthrough", (1, 6 * na), what,
                      lambda f: f.size != 1 or (0 <= f[0] <= 1))
    if f is None:
        return S.TENSION_FEEDTHROUGH
    return float(f[0]) if f.size == 1 else f.reshape(6, na)


def _wrench_std(meta):
    """``# base_wrench_std:`` two numbers (force [N], moment [N m]) or six, > 0: the bench's
    noise of the base readings against the model (default
    :data:`~tendoscope.setups.sensors.BASE_FORCE_STD_N`, ``BASE_MOMENT_STD_NM``)."""
    f = _meta_numbers(meta, "base_wrench_std", (2, 6), "2 numbers (force [N], moment [N m]) or 6, all > 0",
                      lambda f: f > 0)
    return (S.BASE_FORCE_STD_N, S.BASE_MOMENT_STD_NM) if f is None else tuple(f)


def tendon_std(meta, na, override=None):
    """``# tendon_std:`` one number or one per tendon, > 0 [m]: the bench's noise of the tendon
    readings against the model (default
    :data:`~tendoscope.model.measurement.TENDON_LENGTH_STD_M`); ``override`` (the same form,
    ``--tendon-std``, :attr:`~tendoscope.estimation.setup.ObserverSettings.tendon_std`) takes
    its place. It sets the tendons' noise in a fused measurement, the reference the SDRE
    weights the other sensors against (:func:`~tendoscope.estimation.sdre.default_R`) and the
    Kalman filters' covariance of those readings (also with the tendons alone, where no
    ``measurement_noise`` is given); the SDRE's tendons-only weights stay the paper's."""
    from tendoscope.model.measurement import TENDON_LENGTH_STD_M

    if override is not None:
        f = np.atleast_1d(np.asarray(override, dtype=float))
        if f.size not in (1, na):
            raise InputError("tendon_std", override, f"1 or {na} numbers > 0 [m]")
    else:
        f = _meta_numbers(meta, "tendon_std", (1, na), f"1 or {na} numbers > 0 [m]", lambda f: f > 0)
        if f is None:
            return TENDON_LENGTH_STD_M
    return float(f[0]) if f.size == 1 else f


def declares_tendon_std(meta, override=None) -> bool:
    """Whether the tendons' noise is declared (``override`` or the metadata's ``# tendon_std:``)
    rather than the default."""
    return override is not None or "tendon_std" in (meta or {})


def rest_state(model, u_a0, x0=None) -> np.ndarray:
    """The state ``[q, 0]`` the base sensor's offset is estimated at: the model's statics under
    the first force sample ``u_a0`` [N] as read (load-cell corrected like every reading), the
    shape the rod rests in under the tensions it holds at start-up; ``x0`` (default straight)
    where the statics do not converge. The straight rod is the rest shape only without
    tension: on the CRL runs the start-up tensions (0.1-2.6 N) bend it by several mm at the
    tip, which moves the predicted bending moment by a few 1e-3 N m, the size of the
    wrench's noise against the model (docs/fusion.md)."""
    from tendoscope.estimation.tendon_effects import LoadCellCorrection
    from tendoscope.simulation.statics import statics_state

    xs = np.zeros(2 * model.n) if x0 is None else np.asarray(x0, dtype=float)
    u = np.asarray(u_a0, dtype=float)
    if not np.any(u):
        return xs
    cell = LoadCellCorrection.of(model)
    return statics_state(model, cell(u) if cell is not None else u, fallback=xs)


def sensor_measurement(model, names, recording=None, x0=None, *, base_inertia: bool = S.BASE_WRENCH_INERTIA,
                       bias_samples: int = S.BIAS_SAMPLES, tendon_noise=None):
    """The measurement of ``model`` for the sensor ``names``; ``None`` for the tendons alone
    with the default noise (the observers then keep their fused paths; with a declared noise,
    ``# tendon_std:`` or ``tendon_noise``, a plain
    :class:`~tendoscope.model.measurement.TendonLengths` of that noise, which keeps them too).
    ``recording`` (optional): its metadata set the base sensor's sign and tension
    feed-through and the sensors' noises, and its first ``bias_samples`` base readings (at
    rest, near ``x0``, default straight) set the sensor offset. ``tendon_noise`` [m] (one or
    one per tendon): the tendons' noise, in place of the recording's ``# tendon_std:``.
    ``base_inertia``: the base wrench's prediction includes the inertial terms (else
    quasi-static)."""
    names = parse_sensors(names)
    meta = getattr(recording, "metadata", None) or {}
    if is_tendons_only(names):
        if not declares_tendon_std(meta, tendon_noise):
            return None
        return TendonLengths(model, tendon_std(meta, model.n_a, tendon_noise))
    parts = []
    for s in names:
        if s == "tendons":
            declared = declares_tendon_std(meta, tendon_noise)   # else the sensor default (filter_std)
            parts.append(TendonLengths(model, tendon_std(meta, model.n_a, tendon_noise) if declared else None))
        elif s == "base-wrench":
            sign = _meta_numbers(meta, "base_wrench_sign", (1,), "+1 or -1", lambda f: np.isin(f, (1, -1)))
            sign = S.BASE_WRENCH_SIGN if sign is None else sign[0]
            phi = _feedthrough(meta, model.n_a)
            bw = BaseWrench(model, _wrench_std(meta), sign=int(sign),
                            feedthrough=phi, inertia=base_inertia)
            if recording is not None:
                cols = [recording.sensors.get(c) for c in bw.columns] if recording.sensors else [None]
                if any(c is None for c in cols):
                    raise InputError(f"{recording.path}: columns Fb_x..Mb_z", "missing",
                                     "the base-wrench columns for --sensors base-wrench")
                estimate_bias(bw, np.stack(cols, axis=1), rest_state(model, recording.u_a[0], x0),
                              recording.u_a[0], n=bias_samples)
            parts.append(bw)
        elif s == "imu":
            parts.append(TipIMU(model, (S.IMU_GRAVITY_STD, S.IMU_RATE_STD_RAD_S)))
    return Stack(parts) if len(parts) > 1 else parts[0]
