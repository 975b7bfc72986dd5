"""The sensor model of synthetic experiments: encoders (tendon length change), load cells
(actuator force) and motion capture, with the prototype's hardware as defaults. Used by
the synthetic example (:mod:`tendoscope.experiment.synthetic`), the independent plant
(:mod:`tendoscope.plant`) and the sweeps."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _quantise(v, step: float):
    """``v`` rounded to multiples of ``step`` (unchanged when ``step`` is 0)."""
    v = np.asarray(v, dtype=float)
    return np.round(v / step) * step if step > 0 else v.copy()


@dataclass(frozen=True)
class Sensors:
    """Sensor model of the prototype (defaults: the paper's hardware, our resolutions)."""

    actuator_rate: float = 100.0      # Hz
    mocap_rate: float = 90.0          # Hz (OptiTrack Prime X 22)
    pulley_radius: float = 0.006      # m
    encoder_counts: int = 4096        # counts per revolution
    force_range: float = 20.0         # N (load cell B313-20N)
    force_accuracy: float = 0.0005    # fraction of full scale (0.05 % F.S.) = noise std
    force_step: float = 0.001         # N, written resolution
    mocap_noise: float = 0.3e-3       # m, std per coordinate
    mocap_step: float = 1e-5          # m, written resolution
    static_hold: float = 1.0          # s of mocap averaged per static test reading

    @property
    def encoder_resolution(self) -> float:
        """Tendon length per encoder count [m]."""
        return 2.0 * math.pi * self.pulley_radius / self.encoder_counts

    @property
    def force_noise(self) -> float:
        """Load-cell noise std [N]."""
        return self.force_range * self.force_accuracy

    def length(self, y):
        """Encoder reading of the tendon length change ``y`` [m] (quantised, noise-free;
        exact when the resolution is 0)."""
        return _quantise(y, self.encoder_resolution)

    def force(self, u, rng):
        """Load-cell reading of the actuator force ``u`` [N] (noise, rounding)."""
        u = np.asarray(u, dtype=float)
        v = u + rng.normal(0.0, self.force_noise, size=u.shape)
        return _quantise(v, self.force_step)

    def position(self, p, rng, averaged: int = 1):
        """Motion-capture reading of positions ``p`` [m] (noise, rounding); ``averaged``
        samples averaged per reading (noise std divided by its square root)."""
        p = np.asarray(p, dtype=float)
        v = p + rng.normal(0.0, self.mocap_noise / math.sqrt(averaged), size=p.shape)
        return _quantise(v, self.mocap_step)

    @classmethod
    def from_noise(cls, encoder_step: float, force_sigma: float, mocap_sigma: float,
                   **kw) -> Sensors:
        """Sensors with the given encoder step [m] (0: exact lengths), load-cell noise std
        [N] and motion-capture noise std [m] per coordinate; other fields as ``kw`` or the
        defaults. The encoder keeps :attr:`encoder_counts` and gets the pulley radius that
        gives ``encoder_step``; the load cell keeps :attr:`force_range`."""
        counts = kw.pop("encoder_counts", cls.encoder_counts)
        rng_ = kw.pop("force_range", cls.force_range)
        return cls(pulley_radius=encoder_step * counts / (2.0 * math.pi), encoder_counts=counts,
                   force_range=rng_, force_accuracy=force_sigma / rng_, mocap_noise=mocap_sigma, **kw)

    @property
    def static_samples(self) -> int:
        """Mocap samples averaged per static-test reading."""
        return max(1, int(round(self.static_hold * self.mocap_rate)))


def noisy_sensor_columns(readings: dict, names, rng) -> dict | None:
    """The recording columns of the sensors beyond the tendons (``names``: comma-separated
    or a sequence, as ``--sensors``; the tendons are skipped): each sensor's noise-free
    readings ``readings["base_wrench"]`` / ``readings["imu"]`` ((K, 6): ``Fb_*`` [N],
    ``Mb_*`` [N m]; ``imu_g*`` [-], ``imu_w*`` [rad/s]) plus Gaussian noise of the default
    standard deviations of :mod:`tendoscope.setups.sensors`, drawn from ``rng`` in the order
    of ``names``. ``None`` for the tendons alone; a sensor without readings is a
    ``ValueError``. The one place synthetic base-wrench and IMU readings get their noise
    (plant recordings, sweeps)."""
    from tendoscope.model.measurement_imu import IMU_COLUMNS
    from tendoscope.model.measurement_wrench import WRENCH_COLUMNS
    from tendoscope.setups import sensors as S

    names = names.split(",") if isinstance(names, str) else list(names)
    extra = [n for n in names if n != "tendons"]
    if not extra:
        return None
    out = {}
    for n in extra:
        key, cols, std = {"base-wrench": ("base_wrench", WRENCH_COLUMNS,
                                          (S.BASE_FORCE_STD_N,) * 3 + (S.BASE_MOMENT_STD_NM,) * 3),
                          "imu": ("imu", IMU_COLUMNS, (S.IMU_GRAVITY_STD,) * 3 + (S.IMU_RATE_STD_RAD_S,) * 3)}[n]
        if readings.get(key) is None:
            raise ValueError(f"the plant gives no {n} readings")
        A = np.asarray(readings[key], dtype=float)
        noisy = A + rng.normal(size=A.shape) * np.asarray(std)[None, :]
        out.update({c: noisy[:, j] for j, c in enumerate(cols)})
    return out
