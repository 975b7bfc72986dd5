"""Smoke test of ``tendoscope bench --quick --json`` (keys only, never timings)."""

from __future__ import annotations

import json

from tendoscope.cli import main

KEYS = ("machine", "model_eval_us", "model_eval_us_1tendon", "forward_dynamics_us",
        "forward_dynamics_us_1tendon", "jit_first_call_s", "jit_cache_warm", "jit_compile_s",
        "sim10_t_r", "sim10", "observer_update_us", "table2_t_r", "riccati_us", "estimator_update_us")


def test_bench_quick_json(capsys):
    rc = main(["bench", "--quick", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    d = json.loads(out)
    for key in KEYS:
        assert key in d, key
    dofs = {str(i) for i in range(1, 11)}
    for key in ("model_eval_us", "model_eval_us_1tendon", "forward_dynamics_us",
                "forward_dynamics_us_1tendon"):
        assert set(d[key]) == dofs
        assert all(isinstance(v, float) for v in d[key].values())
    assert {"1tendon-1dof", "1tendon-2dof", "1tendon-3dof", "1tendon-4dof",
            "3tendon-7dof"} <= set(d["observer_update_us"])
    assert set(d["riccati_us"]) == {"4dof", "7dof-3tendon"}
    assert set(d["estimator_update_us"]) == {"sdre", "ekf", "ukf"}
    assert all(isinstance(v, float) and v > 0 for v in d["estimator_update_us"].values())
    for v in d["riccati_us"].values():
        for k in ("scipy_us", "cold_us", "warm_us", "max_rel_diff_cold", "max_rel_diff_warm"):
            assert k in v
    runs = d["sim10"]["runs"]
    assert {"stiff rtol=1e-3", "stiff rtol=1e-4", "stiff rtol=1e-5"} <= set(runs)
    for v in runs.values():
        assert {"t_r", "steps", "f_evals", "max_tip_error_m"} <= set(v)
    assert isinstance(d["sim10_t_r"], float)
    assert isinstance(d["jit_first_call_s"], float)
    assert d["table2_t_r"] is None  # skipped in --quick
    assert {"cpu_count", "python", "numpy", "numba", "openblas_coretype_set"} <= set(d["machine"])


def test_every_case_of_the_estimator_comparison():
    """Every case of the full (non-quick) estimator comparison of ``tendoscope bench``
    (studies.estimators.compare: load-step, fig. 3, fig. 2a and the shipped example, each
    estimator with and without load estimation; issue 19: ``--load tip`` on the example once
    ended in a LinAlgError) runs to the end with finite figures. Shortened runs
    (``SHORT_DURATIONS_S``: each still holds its event -- load step, disturbance, the
    example's first pulls) keep it quick; the cases are all there."""
    import math

    from tendoscope.estimation.registry import BUILTIN
    from tendoscope.studies.estimators import SHORT_DURATIONS_S, compare

    rows = compare(durations=SHORT_DURATIONS_S)
    cases = {(r["scenario"], r["estimator"], r["load"]) for r in rows}
    assert cases == {(s, e, ld) for s in SHORT_DURATIONS_S for e in BUILTIN for ld in (False, True)}
    for r in rows:
        for k in ("mean_tip_error_m", "rms_tip_error_m", "update_us"):
            assert math.isfinite(r[k]), (r["scenario"], r["estimator"], r["load"], k, r[k])
        assert r["mean_tip_error_m"] < 0.1, r            # no blow-up: below 100 mm on 0.25-0.3 m rods
        if r["load"] and r["scenario"] in ("load-step", "fig3"):
            assert math.isfinite(r["mean_load_error_N"]), r
