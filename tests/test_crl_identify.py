"""The CRL identification (``tendoscope identify --crl DIR``, tendoscope.experiment.crl_identify;
issue 17): its independent models against closed forms, and, on the CRL development subset
(skipped where absent: the dataset has no licence and is not shipped), the release fit and
the tendon-compliance fit on one run."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from crl_data import DATA, RUNS, needs_data  # noqa: E402,F401 (tests/crl_data.py)

from tendoscope.cli import main
from tendoscope.experiment import crl
from tendoscope.experiment import crl_identify as ci
from tendoscope.setups import crl as C
from tendoscope.setups import resolve_robot


def test_elastica_without_weight_is_a_circular_arc():
    """No weight, no friction: the tendon's moment r T is constant, so the rod is an arc of
    curvature r T / EI (closed form), to the 2 mm grid's trapezoid error."""
    EI, T = 0.08, 3.0
    x, z = ci.elastica(EI, T, 0.0, np.zeros_like(ci.NODES))
    k = C.CRL_HOLE_RADIUS * T / EI
    s = ci.NODES
    assert np.max(np.hypot(x - np.sin(k * s) / k, z - (1 - np.cos(k * s)) / k)) < 1e-5
    # friction lowers the distal tension: the tip bends less
    xf, zf = ci.elastica(EI, T, 0.2, np.zeros_like(ci.NODES))
    assert zf[-1] < z[-1]


def test_ritz_frequency_of_a_uniform_cantilever():
    """Without gravity tension the Ritz model of a uniform cantilever gives the Euler-Bernoulli
    first frequency (beta L = 1.8751) to 1e-4."""
    EI, m = 0.08, 0.1
    w = np.full(len(ci.NODES), m / (len(ci.NODES) - 1))
    w[[0, -1]] *= 0.5
    f = ci.ritz_frequency(EI, 1.0, np.zeros_like(w), w)
    f_eb = 1.87510407 ** 2 / (2 * math.pi) * math.sqrt(EI / (m / C.CRL_LENGTH * C.CRL_LENGTH ** 4))
    assert f == pytest.approx(f_eb, rel=1e-3)


def test_mass_model_keeps_the_stated_total():
    for m_c in (0.0, 0.01, 0.03):
        assert ci.rod_mass() + ci.disk_masses(m_c).sum() == pytest.approx(C.CRL_MASS)
        assert ci.node_masses(m_c).sum() == pytest.approx(C.CRL_MASS)
    with pytest.raises(Exception, match="m_c"):
        ci.disk_masses(1.0)


def test_identify_crl_refuses_a_folder_without_holds(tmp_path, capsys):
    assert main(["identify", "--crl", str(tmp_path)]) != 0
    assert "ACQUISITION" in capsys.readouterr().err
    assert main(["identify", "--crl", str(tmp_path), "--tension-delay", "soon"]) != 0
    assert "tension-delay" in capsys.readouterr().err


def test_tension_delay_is_checked_before_any_fit(tmp_path, capsys):
    """A delay out of range, with ``--no-compliance`` (nothing to delay) or without ``--crl``
    fails at once, naming the option, before any file is read (the range was checked only
    inside the fit, 29 s in, as ``tension_delay``)."""
    for argv, expect in ((["--crl", str(tmp_path), "--tension-delay", "5"], "magnitude <= 0.9 s"),
                         (["--crl", str(tmp_path), "--tension-delay", "0.05", "--no-compliance"], "--no-compliance"),
                         (["--robot", "prototype", "--tension-delay", "0.1"], "without --crl")):
        assert main(["identify", *argv]) == 2
        err = capsys.readouterr().err
        assert "tension-delay" in err and expect in err and "ACQUISITION" not in err, err


@needs_data
def test_release_fit():
    """The tip release: the measured 1.42 Hz and a small damping ratio (docs/real-robot.md)."""
    r = ci.release(str(DATA / "ACQUISITION_1711_vicon-m10" / "tip_release+y_1"))
    assert r["f"] == pytest.approx(1.42, abs=0.005)
    assert 0.003 < r["zeta"] < 0.01


@needs_data
def test_compliance_fit_on_one_run():
    """The shape fitted to the tracked disks follows them (< 1.5 mm rms), and the tendon
    compliance from plane_x is physical: positive, below 1 mm/N (the shipped figure, from
    all three runs, is 0.23 mm/N); ``tension_delay="auto"`` fits on the delayed tensions."""
    r = resolve_robot("crl-tdcr")
    rigid = replace(r, tendons=tuple(replace(t, compliance=0.0) for t in r.tendons))
    fit = ci.tendon_compliance_fit(rigid, [DATA / "20260127" / "plane_x_angle_150_speed_1"], stride=80)
    assert fit.shape_rms < 1.5e-3
    assert 0.0 < fit.c < 1e-3
    assert set(fit.per) == {("plane_x_angle_150_speed_1", 1), ("plane_x_angle_150_speed_1", 3)}
    assert r.tendons[0].compliance == pytest.approx(2.28e-4, rel=0.01)
    # tension_delay: the shipped file's fit is at the recorded stamps; "auto" delays the
    # tensions by the run's own estimated lead (76-149 ms on the development runs), which
    # must reach the regression (the fit changes)
    assert fit.tension_delays == {"plane_x_angle_150_speed_1": 0.0}
    run = DATA / "20260127" / "plane_x_angle_150_speed_1"
    lead = crl.to_recording(crl.read_run(run)).tension_lead
    fit_d = ci.tendon_compliance_fit(rigid, [run], stride=80, tension_delay="auto")
    assert fit_d.tension_delays["plane_x_angle_150_speed_1"] == pytest.approx(lead, abs=1e-12)
    assert 0.05 < lead < 0.15
    assert fit_d.c != pytest.approx(fit.c, rel=1e-3) and 0.0 < fit_d.c < 1e-3


def _identify_script(monkeypatch, tmp_path):
    """benchmarks/crl_identify.py with the fit replaced by a stand-in that records its calls
    (the writing is what is under test, not the fit)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / "crl_identify.py"
    spec = importlib.util.spec_from_file_location("crl_identify_script", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    calls = []

    class Ident:
        def lines(self):
            return ["EI = 0.092 N m^2"]

    monkeypatch.setattr(mod, "data_dir", lambda: tmp_path)
    monkeypatch.setattr(mod, "identify_crl", lambda *a, **k: calls.append(a) or Ident())
    monkeypatch.setattr(mod, "robot_text", lambda ident: "name = 'crl-tdcr'\n")
    return mod, calls


def test_identify_script_writes_atomically_where_asked(monkeypatch, tmp_path, capsys):
    """``--write`` goes through tendoscope.fileio: the robot file is replaced whole (no
    temporary file left), a read-only file is refused as every tendoscope output is, and a
    path that cannot be written fails before the fit (minutes on the real data), not after."""
    import os

    mod, calls = _identify_script(monkeypatch, tmp_path)
    out = tmp_path / "robot.toml"
    out.write_text("old\n")
    assert mod.main(["--write", str(out)]) == 0
    assert out.read_text() == "name = 'crl-tdcr'\n" and len(calls) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml"]
    assert mod.main([]) == 0 and len(calls) == 2                      # nothing written unasked
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml"]
    out.chmod(0o444)
    try:
        assert mod.main(["--write", str(out)]) == 2
        assert "read-only" in capsys.readouterr().err and len(calls) == 2
        assert out.read_text() == "name = 'crl-tdcr'\n"
    finally:
        os.chmod(out, 0o644)
    assert mod.main(["--write", str(tmp_path / "missing" / "robot.toml")]) == 2
    assert "write" in capsys.readouterr().err and len(calls) == 2     # refused before the fit
