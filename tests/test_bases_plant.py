"""Reduced bases against the independent PyElastica plant (issue 8, item 5).

Statics: the 3-mode fitted basis against the plant with the law matched (``law="linear"``,
40 elements: the plant's tip converges to < 0.5 mm, docs/plant.md). Estimation: the SDRE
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
    plant = ElasticaPlant(robot, element_length=L / 40, law="linear", gravity=PROTOTYPE_GRAVITY)
    for T in tensions:
        plant.relax([T])
        assert np.linalg.norm(plant.tip() - tips[T]) < 0.01 * L, T


@pytest.mark.parametrize("k,limit_mm", [(3, 6.0), (4, 5.0)])
def test_observer_on_plant_recording(pod4, k, limit_mm):
    """Mean tip error after convergence on the plant recording. Measured: 5.6 mm with 3 fitted
    modes, 4.8 mm with 4 (31 mm for the paper's ky=1,ex=0, 9.9 mm for the old default
    ky=3,ex=0); the remaining error is mostly the plant's native law (n/e, m/e^3), which the
    linear-law observer does not model (issue 8, item 4)."""
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import RecordingWarning, load_recording

    robot = preset("prototype")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(DATA / "prototype_random.csv", 1, robot_length=robot.rod.L)
    m = GVSModel(robot, _leading(pod4, k), Loads(gravity=PROTOTYPE_GRAVITY))
    rep = estimate_recording(rec, m)
    assert rep.convergence_time is not None
    assert rep.mean_tip_error_converged < limit_mm * 1e-3
