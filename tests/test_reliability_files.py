"""Issue 20 (files, sweeps, paths, CLI): estimate's --max-gap policy, the tendon-length sign
heuristic, signals deferred around compiled calls (exit 130, output intact), exact estimate
output, and one-line errors for absurd CLI values, robot files and sweep specs."""

import os
import signal

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.errors import InputError
from tendoscope.experiment.recording import Recording, save_recording

BASE = ["--robot", "paper-1tendon", "--basis", "ky=1"]


def one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tendoscope: error:"), err
    return err[0]


def recording(path, flip=False, gap_at=None, K=120):
    t = 0.01 * np.arange(K)
    if gap_at is not None:
        t[gap_at:] += 0.5
    T = 1.0 + 0.5 * np.sin(2 * np.pi * 1.5 * t)
    y = -2e-3 * T[:, None]                    # reeled in as the tension rises
    save_recording(path, Recording(t, -y if flip else y, -T[:, None], np.zeros(0), np.zeros((0, 3))),
                   t_decimals=None, y_decimals=None, force_decimals=None, position_decimals=None)
    return str(path)


# ------------------------------------------------------------------ estimate


def test_estimate_max_gap_resets_like_live(tmp_path, capsys):
    from tendoscope.experiment.evaluation import read_estimates

    rec = recording(tmp_path / "gap.csv", gap_at=60)
    out = tmp_path / "est.csv"
    assert main(["estimate", rec, *BASE, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "gap of 0.51 s > max-gap 0.1 s" in text and "restarted" in text
    _, t, q, qd, st = read_estimates(out)
    assert st[60] == "reset" and st.count("reset") == 1
    assert main(["estimate", rec, *BASE, "--max-gap", "1", "--out", str(out)]) == 0
    assert "max-gap" not in capsys.readouterr().out
    assert "reset" not in read_estimates(out)[4]
    assert main(["estimate", rec, *BASE, "--max-gap", "-1"]) == 2
    assert "max_gap" in one_error_line(capsys)


def test_estimate_warns_about_a_flipped_length_sign(tmp_path, capsys):
    assert main(["estimate", recording(tmp_path / "ok.csv"), *BASE]) == 0
    assert "flipped" not in capsys.readouterr().out
    assert main(["estimate", recording(tmp_path / "flip.csv", flip=True), *BASE]) == 0
    assert "is the sign of y1 flipped" in capsys.readouterr().out


def test_estimate_output_round_trips_exactly(tmp_path):
    from tendoscope.experiment.evaluation import estimate_recording, read_estimates, write_estimates
    from tendoscope.experiment.recording import load_recording
    from tendoscope.model.basis import StrainBasis
    from tendoscope.model.gvs import GVSModel
    from tendoscope.setups import preset

    rec = load_recording(recording(tmp_path / "r.csv"))
    rep = estimate_recording(rec, GVSModel(preset("paper-1tendon"), StrainBasis.parse("ky=1")))
    write_estimates(tmp_path / "e.csv", rep)
    _, t, q, qd, _ = read_estimates(tmp_path / "e.csv")
    np.testing.assert_array_equal(t, rep.t)
    np.testing.assert_array_equal(q, rep.q)
    np.testing.assert_array_equal(qd, rep.qdot)


def test_sigterm_during_compiled_calls_is_deferred_exit_130_output_intact(tmp_path, capsys, monkeypatch):
    """SIGTERM arriving inside the observer update (compiled code) only sets the stop
    request; the loop stops after that sample: exit 130, the old output untouched."""
    from tendoscope.estimation.sdre import SDREObserver

    rec = recording(tmp_path / "r.csv")
    out = tmp_path / "est.csv"
    out.write_text("old results\n")
    calls = []
    orig = SDREObserver.update

    def update(self, *a, **k):
        calls.append(1)
        if len(calls) == 5:
            os.kill(os.getpid(), signal.SIGTERM)   # handled at once: must not raise in here
        return orig(self, *a, **k)

    monkeypatch.setattr(SDREObserver, "update", update)
    assert main(["estimate", rec, *BASE, "--out", str(out)]) == 130
    assert len(calls) == 5 and out.read_text() == "old results\n"
    assert "interrupted" in capsys.readouterr().err
    assert [f for f in os.listdir(tmp_path) if f.startswith(".")] == []


# ------------------------------------------------------------------ CLI values


def test_example_generate_duration_bounded_like_simulate(tmp_path, capsys):
    assert main(["example", "generate", str(tmp_path / "d"), "--duration", "1e9", "--plant", "gvs"]) == 2
    assert "duration" in one_error_line(capsys)
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("spec", ["ky=2,,", "ky=2,", ",ky=2", "ky=1_0"])
def test_basis_spec_strict(capsys, spec):
    assert main(["statics", "--robot", "paper-1tendon", "--basis", spec, "--tension", "1"]) == 2
    assert "basis" in one_error_line(capsys)


def test_model_refuses_absurd_q():
    from tendoscope.model.basis import StrainBasis
    from tendoscope.model.gvs import GVSModel
    from tendoscope.setups import preset

    m = GVSModel(preset("paper-1tendon"), StrainBasis.parse("ky=1"))
    for q in (1e300, -2e6, np.nan, np.inf):
        with pytest.raises(InputError, match="q"):
            m.tip(np.full(m.n, q))
    assert np.isfinite(m.tip(np.full(m.n, 10.0))[0]).all()


# ------------------------------------------------------------------ robot files


def test_deeply_nested_robot_header_is_one_line(tmp_path, capsys):
    p = tmp_path / "deep.toml"
    p.write_text("[" + ".".join(["a"] * 1000) + "]\n")
    for argv in (["robot", "show", str(p)], ["statics", "--robot", str(p), "--basis", "ky=1", "--tension", "1"]):
        assert main(argv) == 2
        assert "nested more than 8" in one_error_line(capsys)


def test_robot_file_over_the_size_limit_says_so(tmp_path, capsys):
    p = tmp_path / "big.toml"
    p.write_text("# " + "x" * 1_100_000 + "\n")
    assert main(["robot", "show", str(p)]) == 2
    line = one_error_line(capsys)
    assert "at most 1000000 bytes" in line and "existing" not in line


def test_input_error_is_not_a_value_error():
    assert not issubclass(InputError, ValueError)


# ------------------------------------------------------------------ sweeps


def test_sweep_grid_size_checked_before_expanding():
    from tendoscope.sweep.spec import parse_spec

    big = {"grid": {"mismatch.E": [1 + i / 1e4 for i in range(10_000)],
                    "estimator.Q": [1.0 + i for i in range(10_000)]}}
    with pytest.raises(InputError, match="at most 100000 tasks"):
        parse_spec(big)
    small = {"grid": {"mismatch.E": [1.0, 1.1], "estimator.Q": [1.0, 2.0, 3.0]}}
    with pytest.raises(InputError, match="at most 5 tasks"):
        parse_spec(small, max_tasks=5)
    assert parse_spec(small, max_tasks=6).n_tasks == 6


def test_sweep_spec_nesting_bounded(tmp_path, capsys):
    from tendoscope.sweep.spec import load_spec, parse_spec

    p = tmp_path / "deep.toml"
    p.write_text("[sweep]\nname = " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(InputError):
        load_spec(p)
    deep = v = {}
    for _ in range(3000):
        v["a"] = {}
        v = v["a"]
    with pytest.raises(InputError, match="nested more than 16"):
        parse_spec({"grid": deep})
    assert main(["sweep", str(p)]) == 2
    one_error_line(capsys)


@pytest.mark.parametrize("key, value", [("sensors.rate", 1e9), ("scenario.duration", 1e9),
                                         ("estimator.substeps", 10**6), ("plant.gravity", [0, 0, -1e4]),
                                         ("mismatch.E", 1e9), ("load.tip_mass", 1e3), ("plant.rtol", 2.0),
                                         ("sensors.mocap_sigma", 0.9)])
def test_sweep_settings_checked_at_parse_time(key, value):
    from tendoscope.sweep.spec import parse_spec

    sec, k = key.split(".")
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        parse_spec({sec: {k: value}})
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        parse_spec({"grid": {sec: {k: [parse_spec({}).base[key], value]}}})


def test_sweep_table_cut_mid_row_reruns_that_row_and_non_utf8_is_one_line(tmp_path, capsys):
    from tendoscope.sweep.store import read_table

    p = tmp_path / "r.csv"
    p.write_text("key,status,mean_tip_error_m\na1,ok,0.001\nb2,ok,0.0012\n")
    assert [r["key"] for r in read_table(p)] == ["a1", "b2"]
    p.write_text("key,status,mean_tip_error_m\na1,ok,0.001\nb2,ok,0.00")      # cut in the last cell
    assert [r["key"] for r in read_table(p)] == ["a1"]
    p.write_text("key,status,mean_tip_error_m\na1,ok,0.001\nb2,ok\n")          # cut before a cell
    assert [r["key"] for r in read_table(p)] == ["a1"]
    p.write_bytes(b"key,status\n\xff\xfe,ok\n")
    with pytest.raises(InputError, match="UTF-8"):
        read_table(p)


def test_sweep_out_and_plot_must_differ(tmp_path, capsys):
    x = str(tmp_path / "x.csv")
    assert main(["sweep", "example", "--out", x, "--plot", x]) == 2
    assert "different file" in one_error_line(capsys)
    assert not os.path.exists(x)
