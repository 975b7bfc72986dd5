"""tendoscope: shape and velocity estimation of tendon-driven soft manipulators.

The names a user needs are importable from here; the layers (robot description -> model ->
simulation / estimation -> experiment -> CLI) live in the subpackages ``model``,
``setups``, ``simulation``, ``estimation``, ``experiment``, ``studies``, ``plots`` and
``cli``.
"""

from __future__ import annotations

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("tendoscope")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

_PUBLIC = {
    # robot description and set-ups
    "Robot": "tendoscope.model.robot", "Rod": "tendoscope.model.robot",
    "Taper": "tendoscope.model.robot", "Tendon": "tendoscope.model.robot",
    "DiskTendon": "tendoscope.model.robot", "RadialRouting": "tendoscope.model.robot",
    "preset": "tendoscope.setups", "load_robot": "tendoscope.model.robotfile",
    "resolve_robot": "tendoscope.setups",
    # model
    "StrainBasis": "tendoscope.model.basis", "GVSModel": "tendoscope.model.gvs",
    "Loads": "tendoscope.model.gvs", "PointLoad": "tendoscope.model.gvs",
    # simulation
    "solve_statics": "tendoscope.simulation.statics", "simulate": "tendoscope.simulation.simulate",
    # estimation
    "SDREObserver": "tendoscope.estimation.sdre", "EKF": "tendoscope.estimation.ekf",
    "UKF": "tendoscope.estimation.ukf", "LoadAugmentation": "tendoscope.estimation.load",
    "observability_at": "tendoscope.estimation.observability",
    # experiment
    "load_recording": "tendoscope.experiment.recording",
    "estimate_recording": "tendoscope.experiment.evaluation",
    # errors
    "InputError": "tendoscope.errors", "TendoscopeError": "tendoscope.errors",
    "Status": "tendoscope.status",
}

__all__ = sorted(_PUBLIC) + ["__version__"]


def __getattr__(name: str):
    """Import the public names lazily, so ``import tendoscope`` (and ``tendoscope --help``)
    stays fast and does not load numba until a model is used."""
    try:
        module = _PUBLIC[name]
    except KeyError:
        raise AttributeError(f"module 'tendoscope' has no attribute {name!r}") from None
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
