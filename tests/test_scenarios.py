"""The paper's scenarios run end to end (shortened) and meet the paper's claims."""

import functools
import json

import numpy as np

from tendoscope.cli import main
from tendoscope.studies import paper as scenarios


def test_fig2a_converges_within_2s_for_all_four_bases(monkeypatch, capsys):
    monkeypatch.setitem(scenarios.SCENARIOS, "fig2a",
                        (functools.partial(scenarios.fig2a, duration=2.2), scenarios.summarize_fig2a))
    assert main(["reproduce", "fig2a", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["ndof"] for r in rows] == [1, 2, 3, 4]
    for r in rows:
        assert r["converged_within_s"] is not None and r["converged_within_s"] < 2.0
        assert r["tip_error_cm_at"][0] > 3.0  # started ~3.4 cm away
        assert set(r) >= {"ndof", "tip_error_cm_at", "converged_within_s"}


def test_fig3_case_definitions():
    cases = scenarios.fig3(duration=1.6)
    assert [c.ndof for c in cases] == [7, 7]
    for c in cases:
        e = c.tip_error
        assert e[0] > 0.05 and np.all(np.isfinite(e))
        assert c.converged_within() is not None and c.converged_within() < 1.6
    s = scenarios.summarize_fig3(cases)
    assert set(s[0]) >= {"case", "mean_tip_error_cm_after_convergence", "converged_within_s"}
