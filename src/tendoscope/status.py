"""One vocabulary for outcomes: :class:`Status` of solvers (statics, integrators, Riccati),
estimators and fits.

``Status`` is a :class:`enum.StrEnum`, so a member compares equal to its string value
(``Status.OK == "ok"``), prints as it and serialises to JSON as it: the string statuses of the
recordings, reports and JSON outputs are unchanged. The older flags stay as aliases where
the JSON output needs them: ``StaticsResult.converged``, ``SimulationResult.success``,
``RiccatiResult.ok`` are each ``status is Status.OK``.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """Outcome of a solve or an estimate; only :attr:`OK` is a success."""

    OK = "ok"                        #: converged / succeeded / a valid estimate
    NOT_CONVERGED = "not_converged"  #: an iteration stopped before its tolerance (statics, Riccati, fit)
    FAILED = "failed"                #: an integrator stopped early (step-size underflow, non-finite state)
    NOT_DETECTABLE = "not_detectable"  #: no stabilising Riccati solution (an unobservable unstable mode)
    INVALID_INPUT = "invalid_input"  #: non-finite or ill-shaped matrices given to a solver
    GAIN_FALLBACK = "gain_fallback"  #: estimator: Riccati failed, last valid gain kept
    NO_GAIN = "no_gain"              #: estimator: Riccati failed before any valid gain, open loop
    DIVERGED = "diverged"            #: estimator: propagation gave non-finite numbers, estimate held

    @property
    def ok(self) -> bool:
        return self is Status.OK

    @classmethod
    def of(cls, success: bool, failure: Status | None = None) -> Status:
        """``OK`` if ``success`` else ``failure`` (default :attr:`NOT_CONVERGED`)."""
        return cls.OK if success else (failure or cls.NOT_CONVERGED)
