"""Slack tendons (issue 17): a tendon at or below the slack threshold bounds its path from one
side only. Its length reading leaves the sample's correction in the SDRE, EKF and UKF where it
agrees with slack (the motor let out at least the estimate's path), and only then."""

from __future__ import annotations

import numpy as np
import pytest

from tendoscope.estimation.registry import make_estimator
from tendoscope.model.gvs import GVSModel
from tendoscope.model.measurement import Stack, TendonLengths, tendon_channels
from tendoscope.setups import SLACK_TENSION, preset


@pytest.fixture(scope="module")
def model():
    return GVSModel(preset("paper-3tendon").with_law("linear"), "ky=1,kz=1")


def _run(model, est, y_slack, slack, T_slack=0.0, steps=6):
    """Estimates after ``steps`` samples with tendon 1 pulled (2 N), tendon 3 at ``T_slack``
    reading ``y_slack`` [m]."""
    e = make_estimator(est, model, None, slack_tension=slack)
    u = np.array([-2.0, 0.0, -T_slack])
    y = np.array([-0.004, 0.002, y_slack])
    for k in range(steps):
        out = e.update(0.01 * k, y, u)
    return np.concatenate([out.q, out.qdot])


@pytest.mark.parametrize("est", ["sdre", "ekf", "ukf"])
def test_slack_reading_does_not_pull_the_estimate(model, est):
    a = _run(model, est, 0.03, SLACK_TENSION)       # a wild let-out reading on the slack tendon
    b = _run(model, est, 0.05, SLACK_TENSION)       # (above the estimate's path: slack)
    assert np.array_equal(a, b)
    # one-sided: a reading below the estimate's path (the motor let out less than the
    # estimate needs) is not slack-consistent and pulls the estimate back
    g = _run(model, est, -0.03, SLACK_TENSION)
    assert np.max(np.abs(g - a)) > 1e-5
    # without masking, or when the tendon carries tension, the same reading moves the estimate
    c, d = _run(model, est, 0.0, None), _run(model, est, 0.03, None)
    assert np.max(np.abs(c - d)) > 1e-5
    e, f = _run(model, est, 0.0, SLACK_TENSION, T_slack=1.0), _run(model, est, 0.03, SLACK_TENSION, T_slack=1.0)
    assert np.max(np.abs(e - f)) > 1e-5


def test_tendon_channels(model):
    tl = TendonLengths(model)
    assert tendon_channels(tl).tolist() == [0, 1, 2]
    assert tendon_channels(Stack([tl])).tolist() == [0, 1, 2]


def test_bad_slack_threshold(model):
    from tendoscope.errors import InputError

    with pytest.raises(InputError, match="slack_tension"):
        make_estimator("sdre", model, None, slack_tension=-1.0)
