"""Named tendon input waveforms (tension profiles), as functions of time.

Every waveform returns actuator forces ``u_a(t)`` [N] in the paper's sign convention
(negative = pulling, ``u_a = -T``), one per tendon. Tendons can only pull, so every
waveform here keeps ``T(t) >= 0``.

Choices where the paper is silent (Section IV "sinusoidal input of amplitude 7 N"):
the pulling-only form is the raised cosine ``T(t) = A (1 - cos(omega t)) / 2``, which
starts at zero tension with zero slope (the rod starts at rest) and swings between 0 and
``A``. The three-tendon "circle" input phases the tendons 120 deg apart,
``T_k(t) = A (1 - cos(omega t - 2 pi k / 3)) / 2`` ramped in over the first period, so
the tip draws a circle around the axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, check_finite
from tendoscope.parsing import parse_float, parse_int


@dataclass(frozen=True)
class Waveform:
    """A tension waveform; call it with a time [s] to get ``u_a`` [N] (n_tendons,)."""

    kind: str
    n_tendons: int
    amplitude: float = 7.0   # N
    omega: float = 5.0       # rad/s
    tendon: int = 0          # for single-tendon waveforms: which tendon (0-based)
    t_on: float = 0.0        # s, step waveform
    seed: int = 0            # random waveform
    bandwidth: float = 2.0   # Hz, random waveform

    def __post_init__(self):
        if self.kind not in WAVEFORMS:
            raise InputError("input", self.kind, "one of " + ", ".join(WAVEFORMS))
        check_finite("input.amplitude", self.amplitude, nonneg=True, unit="N")
        limits.check("input.amplitude", self.amplitude, "force")
        check_finite("input.omega", self.omega, nonneg=True, unit="rad/s")
        limits.check("input.omega", self.omega, "input_frequency", scale=2 * math.pi, unit="rad/s")
        check_finite("input.t_on", self.t_on, unit="s")
        check_finite("input.bandwidth", self.bandwidth, positive=True, unit="Hz")
        limits.check("input.bandwidth", self.bandwidth, "input_frequency")
        if not 0 <= int(self.seed) < 2**63:
            raise InputError("input.seed", self.seed, "an integer seed >= 0")
        if not 0 <= self.tendon < max(self.n_tendons, 1):
            raise InputError("input.tendon", self.tendon + 1, f"a tendon number in 1..{self.n_tendons}")
        if self.kind == "circle" and self.n_tendons < 3:
            raise InputError("input", "circle", "a robot with 3 or more tendons (circle input)")
        if self.kind == "random":
            rng = np.random.default_rng(self.seed)
            nf = 24
            freqs = rng.uniform(0.05, self.bandwidth, size=(self.n_tendons, nf))
            phases = rng.uniform(0, 2 * np.pi, size=(self.n_tendons, nf))
            amps = rng.uniform(0.2, 1.0, size=(self.n_tendons, nf)) / np.sqrt(freqs / self.bandwidth + 0.3)
            object.__setattr__(self, "_rand", (freqs, phases, amps / amps.sum(axis=1, keepdims=True)))

    def tension(self, t: float) -> np.ndarray:
        """Tendon tensions ``T(t) >= 0`` [N]."""
        A, w = self.amplitude, self.omega
        T = np.zeros(self.n_tendons)
        if self.kind == "zero":
            return T
        if self.kind == "sine":
            T[self.tendon] = A * 0.5 * (1.0 - np.cos(w * t))
        elif self.kind == "constant":
            T[self.tendon] = A
        elif self.kind == "step":
            T[self.tendon] = A if t >= self.t_on else 0.0
        elif self.kind == "circle":
            ramp = min(1.0, t * w / (2 * np.pi)) if w > 0 else 1.0
            for k in range(3):
                T[k] = ramp * A * 0.5 * (1.0 - np.cos(w * t - 2 * np.pi * k / 3))
        elif self.kind == "random":
            freqs, phases, amps = self._rand
            s = np.sum(amps * np.sin(2 * np.pi * freqs * t + phases), axis=1)  # in [-1, 1]
            ramp = min(1.0, t / 1.0)
            T[:] = ramp * A * 0.5 * (1.0 + s)
        return T

    def __call__(self, t: float) -> np.ndarray:
        return -self.tension(t)


WAVEFORMS = ("zero", "sine", "constant", "step", "circle", "random")


def parse_input(spec: str, n_tendons: int) -> Waveform:
    """Parse ``kind[:key=value,...]``, e.g. ``sine:amp=7,omega=5,tendon=1``,
    ``circle:amp=7,omega=5``, ``constant:amp=2``, ``random:amp=6,seed=3,bandwidth=1.5``.

    Keys: ``amp`` [N], ``omega`` [rad/s], ``tendon`` (1-based), ``t_on`` [s], ``seed``,
    ``bandwidth`` [Hz].
    """
    kind, _, rest = spec.partition(":")
    kw: dict = {}
    names = {"amp": "amplitude", "omega": "omega", "tendon": "tendon", "t_on": "t_on",
             "seed": "seed", "bandwidth": "bandwidth"}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        k, _, v = item.partition("=")
        if k not in names:
            raise InputError("input." + k, v, "one of keys " + ", ".join(names))
        try:
            val = parse_int(v) if k in ("tendon", "seed") else parse_float(v)
        except ValueError:
            raise InputError("input." + k, v, "an integer" if k in ("tendon", "seed") else "a number") from None
        if k == "tendon":
            kw["tendon"] = val - 1
        else:
            kw[names[k]] = val
    return Waveform(kind.strip(), n_tendons, **kw)
