"""Time integrators for ``x' = f(t, x)``.

* :class:`RK45` -- adaptive explicit Dormand-Prince 5(4) (MATLAB ``ode45``);
  for non-stiff models.
* :class:`RK4` -- classic fixed-step Runge-Kutta; for fixed-rate loops.
* :class:`Radau5` (alias :class:`Stiff`) -- adaptive implicit Radau IIA of
  order 5 using a Jacobian (user ``jac(t, x)`` or finite differences); for
  stiff models.  This is the recommended integrator for the soft-robot
  models (damped high-frequency elongation modes make them stiff).

Use :func:`get_integrator` to build one by name::

    integ = get_integrator("stiff", rtol=1e-4, atol=1e-7)
    sol = integ.integrate(f, (0.0, 2.0), x0, jac=jac)
"""

from __future__ import annotations

from tendoscope.errors import InputError
from tendoscope.simulation.integrators.base import (
    Adaptive,
    Implicit,
    Integrator,
    Solution,
    UsesJacobian,
)
from tendoscope.simulation.integrators.radau import Radau5, Stiff
from tendoscope.simulation.integrators.rk4 import RK4
from tendoscope.simulation.integrators.rk45 import RK45, DormandPrince

__all__ = [
    "Adaptive",
    "DormandPrince",
    "Implicit",
    "Integrator",
    "INTEGRATORS",
    "RECOMMENDED",
    "RK4",
    "RK45",
    "Radau5",
    "Solution",
    "Stiff",
    "UsesJacobian",
    "get_integrator",
]

#: name of the integrator to use for the (stiff) soft-robot models
RECOMMENDED = "stiff"

#: registry: name -> class (several names may point to one class)
INTEGRATORS: dict[str, type[Integrator]] = {
    "rk45": RK45,
    "dopri5": RK45,
    "rk4": RK4,
    "stiff": Radau5,
    "radau5": Radau5,
    "radau": Radau5,
}


def get_integrator(name: str, **options) -> Integrator:
    """Build an integrator by (case-insensitive) name with its options.

    >>> get_integrator("rk4", dt=1e-4)
    RK4(dt=0.0001, max_steps=100000000)

    Raises ``ValueError`` for an unknown name (the message lists the valid
    ones) and ``TypeError`` for options the integrator does not take.
    """
    if not isinstance(name, str):
        raise InputError("integrator", name, "an integrator name (a string)")
    key = name.strip().lower()
    try:
        cls = INTEGRATORS[key]
    except KeyError:
        valid = ", ".join(repr(k) for k in INTEGRATORS)
        raise InputError("integrator", name, f"one of {valid}") from None
    try:
        return cls(**options)
    except TypeError as exc:
        raise TypeError(f"invalid options for integrator {name!r} ({cls.__name__}): {exc}") from exc
