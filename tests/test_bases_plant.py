"""Reduced bases against the independent PyElastica plant (issue 8, item 5).

Statics: the 3-mode fitted basis (default incompressible law) against the plant with the law
matched (its native law n/e, m/e^3, 40 elements: the plant's tip converges to < 0.5 mm, docs/plant.md). Estimation: the SDRE
observer on the shipped plant recording ``tests/data/plant/prototype_random.csv`` (native
PyElastica law, disk friction, gravity, random pulls 0-7 N, the paper's sensor noise).
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings

import numpy as np
import pytest

from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY

pytest.importorskip("elastica")

DATA = pathlib.Path(__file__).parent / "data" / "plant"


@pytest.fixture(scope="module")
def pod4():
    from tendoscope.simulation.basis_fit import fit_pod_basis

    return fit_pod_basis(preset("prototype"), 4, 7.0, PROTOTYPE_GRAVITY)


def _leading(fb, k):
    return dataclasses.replace(fb, modes=fb.modes[:k], energy_fraction=fb.energy_fraction[:k])


def test_fitted_3dof_statics_within_1pct_of_plant(pod4):
    from tendoscope.plant.rod import ElasticaPlant
    from tendoscope.studies.bases import tip_path

    robot = preset("prototype")
    L = robot.rod.L
    tensions = (0.0, 1.0, 2.0, 3.0)
    tips = tip_path(robot, _leading(pod4, 3), tensions, PROTOTYPE_GRAVITY)
    plant = ElasticaPlant(robot, element_length=L / 40, law="native", gravity=PROTOTYPE_GRAVITY)
    for T in tensions:
        plant.relax([T])
        assert np.linalg.norm(plant.tip() - tips[T]) < 0.01 * L, T


def _plant_recording(name, robot):
    from tendoscope.experiment.recording import RecordingWarning, load_recording

    with warnings.catch_warnings():      # load-cell noise near 0 N: readings read as slack
        warnings.simplefilter("ignore", RecordingWarning)
        return load_recording(DATA / f"{name}.csv", robot.n_tendons, robot_length=robot.rod.L)


@pytest.mark.parametrize("k,limit_mm", [(3, 3.0), (4, 2.5)])
def test_fitted_observer_on_plant_recording(pod4, k, limit_mm):
    """Mean tip error after convergence on the plant recording (a), with the modes of a
    stored fit (``tendoscope basis fit``). Measured: 1.5 mm with 3 modes, 1.1 mm with 4
    (30.5 mm for the paper's ky=1,ex=0)."""
    from tendoscope.experiment.evaluation import estimate_recording

    robot = preset("prototype")
    rec = _plant_recording("prototype_random", robot)
    m = GVSModel(robot, _leading(pod4, k), Loads(gravity=PROTOTYPE_GRAVITY))
    rep = estimate_recording(rec, m)
    assert rep.convergence_time is not None
    assert rep.mean_tip_error_converged < limit_mm * 1e-3


@pytest.mark.parametrize("name,max_dof,limit_mm", [("prototype_random", 3, 3.0), ("paper3_circle", 7, 5.0)])
def test_default_observer_on_plant_recordings(name, max_dof, limit_mm):
    """The default observer (``tendoscope estimate`` without ``--basis``: run-time POD modes of
    the recording's robot file, the default incompressible law) on the plant recordings:
    (a) one tendon, random pulls 0-7 N, at most 3 DoF; (b) three tendons on a circle, 0-7 N
    per tendon, at most 7 DoF (issue 8). Measured 1.5 mm (3 DoF) and 4.5 mm (6 DoF, the default
    since issue 19; 4.4 mm with the earlier 4)."""
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.model.robotfile import load_robot
    from tendoscope.setups.bases import default_observer_basis
    from tendoscope.simulation.basis_fit import resolve_basis

    robot = load_robot(DATA / f"{name}_robot.toml")
    assert robot.rod.law == "incompressible"
    rec = _plant_recording(name, robot)
    g = rec.gravity
    m = GVSModel(robot, resolve_basis(default_observer_basis(robot), robot, g), Loads(gravity=g))
    assert m.n <= max_dof
    rep = estimate_recording(rec, m)
    assert rep.convergence_time is not None
    assert rep.mean_tip_error_converged < limit_mm * 1e-3
