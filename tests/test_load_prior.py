"""Load estimation that does no harm on a run with no load (issue 19, item 5).

With one tendon and one estimated load component the load explains every reading exactly
at steady state, so the model's own tendon-length error reads as load. The SDRE's decay
shift on the load made it converge at ``2 alpha`` or faster whatever its weight, so it
followed that error: on the one-tendon PyElastica recording ``prototype_random`` (no load;
independent plant, not tendoscope's model) ``--load tip`` took the mean tip error from 1.56
to 2.51 mm with a phantom load of 13 mN RMS. Without the shift, at the weight
``SDRE_LOAD_NOISE_FEW_READINGS``, the load's rate is its prior's: 1.59 mm, 2 mN RMS
(docs/estimators.md, "Load estimation that does no harm").
"""

from __future__ import annotations

import pathlib
import warnings

import numpy as np
import pytest

from tendoscope.estimation.load import (
    SDRE_LOAD_NOISE,
    SDRE_LOAD_NOISE_FEW_READINGS,
    LoadAugmentation,
)
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.setups.observers import SDRE_LOAD_ALPHA

DATA = pathlib.Path(__file__).parent / "data" / "plant"


@pytest.fixture(scope="module")
def one_tendon_model():
    """The CLI's default observer model for the ``prototype`` recordings (``pod:dof=3``
    fitted at run time to the robot file of the plant runs, under gravity -z)."""
    from tendoscope.estimation.setup import ObserverSettings, observer_model
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(DATA / "prototype_random_robot.toml")
    return observer_model(robot, ObserverSettings(), (0.0, 0.0, -9.81))


@pytest.fixture(scope="module")
def unloaded_one_tendon(one_tendon_model):
    """``prototype_random`` (10 s, one tendon, no load) and its observer model."""
    from tendoscope.experiment.recording import RecordingWarning, load_recording

    with warnings.catch_warnings():      # load-cell noise near 0 N: readings read as slack
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(DATA / "prototype_random.csv", 1, robot_length=one_tendon_model.L)
    assert rec.gravity == (0.0, 0.0, -9.81)
    return rec, one_tendon_model


def test_load_estimate_does_no_harm_on_an_unloaded_one_tendon_plant_run(unloaded_one_tendon):
    from tendoscope.experiment.evaluation import estimate_recording

    rec, m = unloaded_one_tendon
    plain = estimate_recording(rec, m)
    rep = estimate_recording(rec, m, load_points=[m.L])
    assert rep.counts == {"ok": len(rec.t)}
    late = rep.truth_t >= 1.0
    e0, e1 = float(np.mean(plain.tip_error[late])), float(np.mean(rep.tip_error[late]))
    # issue 19 item 5's bar, at most 10 % (or 0.3 mm); late window 1.55 mm without --load, within
    # 5 % with it until the SDRE's load decayed along weakly observed directions
    # (SDRE_LOAD_WEAK_DECAY, which removed the phantom loads of other bases: ky=3,ex=0 on the
    # shipped example 8.1 -> 11.4 mm, now 8.3 mm), 1.64 mm (+5.4 %) since
    assert e1 <= max(1.10 * e0, e0 + 0.3e-3), (e0, e1)
    w = rep.load[rec.t >= 2.0][:, rep.load_status.index("estimated")]
    assert float(np.sqrt(np.mean(w ** 2))) < 5e-3, w   # [N]


def test_load_shift_and_weight_follow_the_spare_readings():
    """The rule of SDREObserver._load_shift / _load_weight: with spare readings (three
    tendons, two observable components) the fast shift and the large weight; with one
    reading per component no shift and the smaller weight; a given load_noise or load_alpha
    wins."""
    one = GVSModel(preset("paper-1tendon"), "ky=2,ex=0", Loads((0.0, 0.0, -9.81)))
    o = SDREObserver(one, load=LoadAugmentation(one))
    assert o.load_alpha == 0.0 and o.Q[-1, -1] == pytest.approx(SDRE_LOAD_NOISE_FEW_READINGS ** 2)
    o = SDREObserver(one, load=LoadAugmentation(one, load_noise=7.0), load_alpha=2.0)
    assert o.load_alpha == 2.0 and o.Q[-1, -1] == pytest.approx(49.0)
    three = GVSModel(preset("paper-3tendon"), "ky=1,kz=1,ex=0", Loads((0.0, 0.0, -9.81)))
    o = SDREObserver(three, load=LoadAugmentation(three))
    assert o.load.n_w == 2 and o.load_alpha == SDRE_LOAD_ALPHA
    assert np.allclose(np.diag(o.Q)[-2:], SDRE_LOAD_NOISE ** 2)


def test_a_real_one_tendon_load_is_still_taken_up(one_tendon_model):
    """The cost of the prior where a load is really applied: the one-tendon PyElastica load
    step (``studies.loads.elastica_one_tendon_load_step``, 0.1 N down on 2-5 s). The SDRE's
    load has the right sign and at least 5 % of the step by the end of the load phase
    (about 9 %; 39 % before ``SDRE_LOAD_WEAK_DECAY``, the EKF's a quarter or more), has decayed to under a third of it 3 s after the load is removed (the slow prior:
    22 mN), and the tip error with ``--load`` stays below
    that without (13.9 against 15.5 mm); the EKF's is well below (8.7 mm)."""
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording
    from tendoscope.studies.loads import ONE_TENDON_STEP_FORCE

    m = one_tendon_model
    rec = load_recording(DATA / "one_tendon_load_step.csv", 1, robot_length=m.L, warn=False)
    assert rec.has_load_truth and "PyElastica" in rec.metadata["source"]
    t = rec.t
    for est in ("sdre", "ekf"):
        plain = estimate_recording(rec, m, estimator=est)
        rep = estimate_recording(rec, m, estimator=est, load_points=[m.L])
        assert rep.counts == {"ok": len(t)}
        e0, e1 = float(np.mean(plain.tip_error)), float(np.mean(rep.tip_error))
        # ekf: 0.75 since the filters' default tendon noise covers the model's error (issue 19,
        # filter defaults): the plain EKF improved 15.5 -> 14.0 mm, the loaded one 8.7 -> 9.8 mm
        assert e1 < (0.95 if est == "sdre" else 0.75) * e0, (est, e0, e1)
        Fz = rep.load[:, 2]
        end_on = (t >= 4.5) & (t < 5.0)
        # the SDRE: 39 % of the step until its load decayed at SDRE_LOAD_WEAK_DECAY along weakly
        # observed directions (issue 19 item 5: a phantom load on other bases), about 9 % since:
        # the bent rod sees this Fz only weakly, where a load and the model's own tendon-length
        # error look alike; the tip error keeps most of the gain (13.4 -> 13.9 mm, 15.5 without)
        frac = 0.05 if est == "sdre" else 0.25
        assert np.all(Fz[end_on] < frac * ONE_TENDON_STEP_FORCE[2]), (est, Fz[end_on].max())
        assert np.max(np.abs(Fz[t >= 8.0 - 1e-9])) < abs(ONE_TENDON_STEP_FORCE[2]) / 3, est


def test_filters_with_load_on_a_stiff_basis_end_in_a_status_not_a_traceback():
    """Issue 19: ``--estimator ukf --basis compliance:ky=5,ex=1 --load tip`` on the shipped
    example raised numpy's LinAlgError from the filter's warm-up (a covariance that is not
    positive definite on that stiff basis); the same failure in the run is the estimator's
    status. Now the run ends with its statuses."""
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(example_path("identified"))
    rec = load_recording(example_path("recording"), 1, robot_length=robot.rod.L, warn=False)
    rec.t, rec.y_a, rec.u_a = rec.t[:20], rec.y_a[:20], rec.u_a[:20]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for est in ("ekf", "ukf"):
            rep = estimate_recording(rec, robot, estimator=est, basis="compliance:ky=5,ex=1",
                                     load_points=[robot.rod.L], gravity=rec.gravity)
            assert sum(rep.counts.values()) == 20 and set(rep.counts) <= {"ok", "diverged"}, rep.counts


@pytest.mark.parametrize("basis", ["compliance:ky=5,ex=1", "ky=4,ex=4"])
def test_ukf_from_a_straight_start_on_a_stiff_basis_stays_ok(basis):
    """The UKF on the shipped example from the straight start on a stiff basis diverged at
    the second prediction and at every later sample: the sigma points, spread by ``P0``
    about a mean off the stiff manifold, went through the frozen step with a nonlinear
    residual 1e2-1e3 times the linear step (``G0 A^-1``-amplified stiff forces). The points
    now take the linear step where that residual is not small; every sample is ok and the
    tip follows the recording."""
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(example_path("identified"))
    rec = load_recording(example_path("recording"), 1, robot_length=robot.rod.L, warn=False)
    rec.t, rec.y_a, rec.u_a = rec.t[:50], rec.y_a[:50], rec.u_a[:50]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rep = estimate_recording(rec, robot, estimator="ukf", basis=basis)
    assert rep.counts == {"ok": 50}, rep.counts
    assert rep.mean_tip_error < 0.03, rep.mean_tip_error   # the straight start is 0.13 m off


def _head(rec, t_end):
    """The first ``t_end`` seconds of ``rec`` (actuator samples and motion capture)."""
    from tendoscope.experiment.recording_types import Recording

    k = int(np.searchsorted(rec.t, t_end))
    m = rec.mocap_t <= rec.t[k - 1]
    return Recording(rec.t[:k], rec.y_a[:k], rec.u_a[:k], rec.mocap_t[m], rec.tip[m], metadata=rec.metadata)


def test_filter_load_does_no_harm_on_the_unloaded_three_tendon_circle_run():
    """The EKF's load prior along directions the tendons barely see (issue 19, item 5;
    ``LoadAugmentation.filter_prior``): on the first 2.5 s of the disk-guided three-tendon
    circle run (independent PyElastica plant, no load; the CLI's default observer model),
    ``--load tip`` took the mean tip error after 1 s from 4.74 to 6.42 mm; the load taken up
    while a direction was seen stayed when the rotating input turned it into one the
    readings barely see. Now within 5 % of the error without load estimation."""
    from tendoscope.estimation.setup import ObserverSettings, observer_model
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(DATA / "paper3_circle_robot.toml")
    m = observer_model(robot, ObserverSettings(estimator="ekf"), (0.0, 0.0, -9.81))
    with warnings.catch_warnings():      # load-cell noise near 0 N: readings read as slack
        warnings.simplefilter("ignore", RecordingWarning)
        rec = _head(load_recording(DATA / "paper3_circle.csv", 3, robot_length=m.L), 2.5)
    plain = estimate_recording(rec, m, estimator="ekf")
    rep = estimate_recording(rec, m, estimator="ekf", load_points=[m.L])
    assert rep.counts == {"ok": len(rec.t)}
    late = rep.truth_t >= 1.0
    e0, e1 = float(np.mean(plain.tip_error[late])), float(np.mean(rep.tip_error[late]))
    assert e1 <= 1.05 * e0, (e0, e1)


def test_filter_load_prior_leaves_well_seen_directions_alone():
    """``filter_prior`` on the paper's three-tendon rod: at rest (both tip-force directions
    seen alike) it changes nothing; bent by one
    tendon at 15 N, the direction the tendons barely see (1/7 of the other's gain) gets a
    noise weight below 0.5 and a decay near ``k / FILTER_LOAD_MEMORY``, the well-seen one neither (checked against the SVD of the
    static map computed here from the SDC blocks)."""
    from tendoscope.estimation.load import FILTER_LOAD_MEMORY
    from tendoscope.simulation.statics import solve_statics

    m = GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=0", Loads((0.0, 0.0, -9.81)))
    aug = LoadAugmentation(m)
    assert aug.n_w == 2
    Qw, r = 0.1 ** 2 * np.eye(2), (2e-3) ** 2 * 0.01
    aug.leak_matrix(np.zeros(aug.nx))
    assert aug.filter_prior(Qw, r) is None            # at rest: both seen alike, no change
    q = solve_statics(m, [-15.0, 0.0, 0.0]).q       # gains 6.3 and 0.9 mm/N
    x = np.r_[q, 0 * q, 0.0, 0.0]
    aug.leak_matrix(x)
    D, lam = aug.filter_prior(Qw, r)
    O = aug.output_map(x)[:, aug.keep]
    _, sv, Vt = np.linalg.svd(O)
    assert sv[1] < 0.2 * sv[0]                       # bent: one direction barely seen
    weak, seen = Vt[1], Vt[0]
    assert abs(weak @ D @ weak) < 0.5 and abs(seen @ D @ seen - 1.0) < 1e-2
    k = 0.1 * sv[0] / np.sqrt(r)
    assert 0.5 * k / FILTER_LOAD_MEMORY < weak @ lam @ weak <= k / FILTER_LOAD_MEMORY
    assert abs(seen @ lam @ seen) < 1e-2 * k
