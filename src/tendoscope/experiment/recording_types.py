"""The in-memory experiment recording (:class:`Recording`), the start of one an observer is
built from (:class:`RecordingHead`) and what reading one reports
(:class:`SkippedSample`, :class:`RecordingWarning`). The CSV format, its reader and writer are
in :mod:`tendoscope.experiment.recording`, which re-exports these names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tendoscope.experiment.table import _parse_vector
from tendoscope.limits import shorten


class RecordingWarning(UserWarning):
    """Bad samples were skipped (or forces clipped) while reading a recording."""


@dataclass(frozen=True)
class SkippedSample:
    """One skipped sample: file ``line`` (1-based), time ``t`` [s] (``None`` if unknown),
    the ``column`` at fault, its ``value`` as written, the ``reason`` and the ``kind``
    (``"actuator"``: the whole row was dropped; ``"mocap"``: one position triple)."""

    line: int
    t: float | None
    column: str
    value: str
    reason: str
    kind: str

    def describe(self) -> str:
        when = f" (t = {self.t:.6g} s)" if self.t is not None else ""
        return f"line {self.line}{when}, column {self.column}: {shorten(self.value)} -- {self.reason}"


class RecordingFacts:
    """What a recording's summary reads, shared by :class:`Recording` and
    :class:`~tendoscope.experiment.recording_blocks.StreamedRecording`: needs ``t`` (K,)
    sample times [s], ``skipped``, ``metadata`` and ``path``."""

    @property
    def n_samples(self) -> int:
        """Number of actuator samples used."""
        return len(self.t)

    @property
    def skipped_samples(self) -> int:
        """Number of actuator rows skipped."""
        return sum(1 for s in self.skipped if s.kind == "actuator")

    @property
    def skipped_mocap(self) -> int:
        """Number of mocap triples dropped."""
        return sum(1 for s in self.skipped if s.kind == "mocap")

    @property
    def duration(self) -> float:
        """Time span of the actuator samples [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def sample_rate(self) -> float:
        """Median actuator sample rate [Hz]."""
        return float(1.0 / np.median(np.diff(self.t), overwrite_input=True)) if len(self.t) > 1 else float("nan")

    @property
    def gravity(self) -> tuple[float, float, float] | None:
        """The ``# gravity:`` metadata [m/s^2], or ``None``."""
        g = self.metadata.get("gravity")
        if g is None:
            return None
        return _parse_vector("gravity", g, 3, "m/s^2", self.path)


@dataclass
class Recording(RecordingFacts):
    """A loaded (or generated) experiment recording; see the module docstring.

    Attributes
    ----------
    t : (K,) actuator sample times [s], strictly increasing.
    y_a : (K, n) tendon length changes [m] (negative = reeled in).
    u_a : (K, n) actuator forces [N] (negative = pulling, ``u = -T``).
    mocap_t : (M,) times [s] of the rows carrying motion-capture data.
    tip : (M, 3) measured tip positions [m] (base frame), ``NaN`` rows where missing.
    fext : (M, 3) ground-truth external tip force [N] (spatial frame), ``NaN`` rows where
        missing (``None``: no ``Fext_*`` columns).
    base_wrench : (M, 6) measured base wrench ``[Fb_x, Fb_y, Fb_z, Mb_x, Mb_y, Mb_z]`` [N, N m]
        (base-frame axes), ``NaN`` where missing (``None``: no ``Fb_*``/``Mb_*`` columns).
    marker_X : arc lengths [m] of the markers (``m1``, ``m2``, ...).
    markers : (M, n_markers, 3) measured marker positions [m], ``NaN`` where missing.
    skipped : every skipped sample (see :class:`SkippedSample`).
    clipped_forces : number of force cells within ``force_tolerance`` above zero, read as 0.
    metadata : ``# key: value`` comments before the header (keys lower-cased).
    force_columns : ``"u"`` or ``"T"`` (what the file had).
    lines : (K,) file line of each actuator sample (``None`` for generated recordings).
    path : the file it was read from, if any.
    warnings : the warning messages issued while reading.
    """

    t: np.ndarray
    y_a: np.ndarray
    u_a: np.ndarray
    mocap_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tip: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    marker_X: tuple[float, ...] = ()
    markers: np.ndarray | None = None
    skipped: list[SkippedSample] = field(default_factory=list)
    clipped_forces: int = 0
    metadata: dict[str, str] = field(default_factory=dict)
    force_columns: str = "u"
    lines: np.ndarray | None = None
    path: str | None = None
    warnings: list[str] = field(default_factory=list)
    fext: np.ndarray | None = None
    base_wrench: np.ndarray | None = None
    sensors: dict | None = None

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        K = len(self.t)
        self.y_a = np.asarray(self.y_a, dtype=float).reshape(K, -1)
        self.u_a = np.asarray(self.u_a, dtype=float).reshape(K, -1)
        self.mocap_t = np.asarray(self.mocap_t, dtype=float).reshape(-1)
        M = len(self.mocap_t)
        self.tip = np.asarray(self.tip, dtype=float).reshape(M, 3) if M else np.zeros((0, 3))
        self.marker_X = tuple(float(x) for x in self.marker_X)
        nm = len(self.marker_X)
        if self.markers is None:
            self.markers = np.full((M, nm, 3), np.nan)
        self.markers = np.asarray(self.markers, dtype=float).reshape(M, nm, 3)
        if self.fext is not None:
            self.fext = np.asarray(self.fext, dtype=float).reshape(M, 3)
        if self.base_wrench is not None:
            self.base_wrench = np.asarray(self.base_wrench, dtype=float).reshape(M, 6)
        if self.sensors is None:
            self.sensors = self._sensor_columns()

    def _sensor_columns(self) -> dict:
        """Sensor readings at the actuator times ``t`` (column -> (K,)): the base wrench
        ``Fb_*``/``Mb_*``, linearly interpolated from the rows that carry it (the CRL import
        puts it on the actuator rows, so there it is exact); ``NaN`` outside their span."""
        out = {}
        if self.base_wrench is not None and len(self.t):
            for j, c in enumerate(("Fb_x", "Fb_y", "Fb_z", "Mb_x", "Mb_y", "Mb_z")):
                v = self.base_wrench[:, j]
                ok = np.isfinite(v)
                if ok.sum() >= 2:
                    out[c] = np.interp(self.t, self.mocap_t[ok], v[ok], left=np.nan, right=np.nan)
        return out

    # ------------------------------------------------------------------ summaries

    @property
    def n_tendons(self) -> int:
        return self.y_a.shape[1]

    @property
    def has_tip(self) -> bool:
        return bool(np.any(np.isfinite(self.tip[:, 0]))) if len(self.tip) else False

    @property
    def truth_t(self) -> np.ndarray:
        """Times [s] of the rows with a measured tip position."""
        return self.mocap_t[np.isfinite(self.tip[:, 0])] if len(self.tip) else np.zeros(0)

    @property
    def truth_tip(self) -> np.ndarray:
        """Measured tip positions [m] (rows with a tip only), (M', 3)."""
        return self.tip[np.isfinite(self.tip[:, 0])] if len(self.tip) else np.zeros((0, 3))

    @property
    def has_load_truth(self) -> bool:
        return self.fext is not None and bool(np.any(np.isfinite(self.fext[:, 0])))

    @property
    def load_truth_t(self) -> np.ndarray:
        """Times [s] of the rows with a ground-truth external force."""
        return self.mocap_t[np.isfinite(self.fext[:, 0])] if self.has_load_truth else np.zeros(0)

    @property
    def load_truth(self) -> np.ndarray:
        """Ground-truth external tip forces [N] (rows that have one), (M', 3)."""
        return self.fext[np.isfinite(self.fext[:, 0])] if self.has_load_truth else np.zeros((0, 3))

    def tension(self) -> np.ndarray:
        """Tendon tensions ``T = -u_a`` [N], (K, n)."""
        return -self.u_a




OBSERVER_METADATA = ("gravity", "tendon_std", "base_wrench_sign", "tension_feedthrough", "base_wrench_std")
"""The ``# key:`` comments of a recording's preamble that change its estimate: ``gravity``
(:attr:`RecordingFacts.gravity`, where ``--gravity`` is not given) and the sensors' bench
facts and noises that :func:`tendoscope.estimation.sensors.sensor_measurement` reads from the
``recording`` given to :func:`tendoscope.estimation.setup.build_observer` (``tendon_std``,
where ``--tendon-std`` is not given; the base sensor's ``base_wrench_sign``,
``tension_feedthrough`` and ``base_wrench_std``). Other keys (``markers``, ``source``,
``base_wrench_band_hz``, ...) are ground truth or information. Listed for the messages of
``tendoscope live`` about such a comment arriving after the preamble (checked against the
source of ``sensor_measurement`` by ``tests/test_live_preamble.py``)."""


@dataclass
class RecordingHead(RecordingFacts):
    """The start of a recording: what an observer is built from before its first estimate,
    as the ``recording`` of :func:`tendoscope.estimation.setup.build_observer` (in place of a
    whole :class:`Recording`). ``tendoscope estimate`` reading a file block by block and
    ``tendoscope live`` reading a stream build their observers from one, so that the
    preamble's settings reach them by the same code as a loaded recording's.

    Attributes
    ----------
    path : where the readings come from (a file, ``"stdin"``, a stream), for messages.
    metadata : the ``# key: value`` comments before the header (keys lower-cased;
        :data:`OBSERVER_METADATA` are those that change the estimate).
    t : (K,) times [s] of the first actuator samples (K >= 1).
    u_a : (K, n) their actuator forces [N] (``u = -T``).
    sensors : their readings of the sensors beyond the tendons (column, e.g. ``Fb_x`` ->
        (K,)), or ``None``: none read (the base sensor's offset then cannot be estimated).
    """

    path: str | None
    metadata: dict[str, str]
    t: np.ndarray
    u_a: np.ndarray
    sensors: dict | None = None
    skipped: tuple = ()

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.u_a = np.asarray(self.u_a, dtype=float).reshape(len(self.t), -1)
        self.metadata = dict(self.metadata or {})
        if self.sensors is not None:
            self.sensors = {c: np.asarray(v, dtype=float).reshape(len(self.t)) for c, v in self.sensors.items()}
