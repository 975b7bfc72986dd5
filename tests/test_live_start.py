"""``tendoscope live --x0 statics`` whose first forces have no converged statics: the
stream goes on from the straight state (one warning naming the forces and the residual,
counted in the summary); no single message ends a live run."""

from __future__ import annotations

import io
import json
import sys

import pytest

from tendoscope.cli import main
from tendoscope.errors import ConvergenceError
from tendoscope.live.engine import LiveEstimator
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import resolve_robot
from tendoscope.simulation.statics import statics_state

ROBOT, BASIS = "paper-1tendon", "ky=2,kz=2,ex=1"
HARD = -500.0   # [N] on the one tendon: continuation stalls at part of the load (review repro)


@pytest.fixture(scope="module")
def model():
    return GVSModel(resolve_robot(ROBOT), BASIS, Loads(gravity=(0.0, 0.0, -9.81)))


def test_first_sample_without_statics_starts_straight(model):
    with pytest.raises(ConvergenceError):   # the premise: these forces have no converged statics
        statics_state(model, [HARD])
    warned = []
    live = LiveEstimator(model, {"x0": "statics", "estimator": "ekf"}, warn=warned.append)
    recs = [live.handle(json.dumps({"t": 0.01 * k, "y": [0.0], "u": [HARD if k < 3 else -1.0]}))
            for k in range(6)]
    assert all(r is not None for r in recs) and live.stats.samples == 6
    assert live.stats.statics_failed == 1 and live.stats.summary()["statics_failed"] == 1
    assert "statics start not converged" in live.stats.summary_line()
    w = [s for s in warned if "x0 = statics" in s]
    assert len(w) == 1 and "-500.0" in w[0] and "residual" in w[0] and "straight" in w[0]


def test_cli_live_goes_on_and_prints_the_summary(monkeypatch, capsys):
    rows = ["t,y1,T1"] + [f"{0.01 * k:.2f},0.0,{-HARD if k < 3 else 1.0}" for k in range(6)]
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(rows) + "\n"))
    rc = main(["live", "--robot", ROBOT, "--basis", BASIS, "--estimator", "ekf", "--x0", "statics"])
    assert rc in (0, 1)   # not 2 (the ConvergenceError); 1 where the 500 N samples diverge the filter
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == 6
    assert "live: 6 samples" in out.err and "started straight" in out.err
