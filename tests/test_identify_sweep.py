"""Calibration from one loading-unloading sweep (issue 18, experiment/identify_sweep.py): on a
sweep of the independent PyElastica plant with known friction, pre-sliding, compliance and
load-cell gain and offset (fixture), the fit recovers them within stated tolerances; bad
sweeps get one-line errors before any fit."""

import os
from dataclasses import replace

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.experiment.identify_sweep import SWEEP_BASIS, identify_sweep, sweep_holds
from tendoscope.experiment.recording import Recording, load_recording
from tendoscope.model.robotfile import load_robot

HERE = os.path.join(os.path.dirname(__file__), "data", "plant")
BASIS = "ky=3,ex=0"

SWEEP = os.path.join(HERE, "sweep10.csv")
"""A sweep 0 -> 2.2 -> 0.3 -> 1.6 -> 1.4 N (ramps and holds of 0.5 s) of the independent plant
(20 elements requested, 21 with the disk breaks) of the prototype (10 disks) with the bench's mu 0.1, pre-sliding
0.5 mm, compliance 0.5 mm/N, load cell gain 1.03 and offset 0.06 N (sweep10-truth.toml); made
by ``benchmarks/friction_calibration.py sweep tests/data/plant/sweep10 --elements 20 --disks 10
--ramp 0.5 --hold 0.5 --levels 0.5 1 1.5 2.2 2.1 1.9 1.4 0.8 0.3 0.5 1 1.6 1.4``. Up to 2.2 N,
where the 20-element plant and the model agree to about 2 mm (docs/friction.md)."""

TOLERANCE = {"mu": 0.005, "presliding": 0.15e-3, "load_gain": 0.025, "load_offset": 0.01}
"""Largest error of each identified value against the plant's truth in the recovery test (our
tolerances, from the plant's own discretisation error, not from the fit's sigma). Measured
with the default sweep basis (sections=disks:ky=2,ex=1,sz=1): mu 0.1004, pre-sliding
0.554 mm, gain 1.045, offset 0.0616 N (docs/friction.md)."""

COMPLIANCE_RANGE = (0.4e-3, 0.9e-3)
"""[m/N] the compliance found must lie here (true 0.5 mm/N; measured 0.71 mm/N): the
21-element plant's tendon reels in 0.34 mm less at 1 N and 0.21 mm more at 2.2 N than the
converged plant (benchmarks/plant_tendon_convergence.py), which the fit reads as about
0.2 mm/N of stretch. The static identification basis ky=5,ex=1 (no shear, one elongation
polynomial) gave 1.15 mm/N: a fit that falls back to it, or ignores the stretch (0), fails."""


@pytest.fixture(scope="module")
def sweep():
    rec = load_recording(SWEEP)
    return rec, load_robot(os.path.join(HERE, "sweep10-nominal.toml")), load_robot(os.path.join(HERE, "sweep10-truth.toml"))


def test_holds_of_the_plant_sweep(sweep):
    rec, nominal, _ = sweep
    h = sweep_holds(rec, nominal.rod.L)
    levels = np.array([0.5, 1, 1.5, 2.2, 2.1, 1.9, 1.4, 0.8, 0.3, 0.5, 1, 1.6, 1.4])
    assert len(h) == len(levels)
    # the cell reads g T + o (g = 1.03, o = 0.06 N): the holds' mean readings, within the noise
    assert np.allclose(-h.u_read[:, 0], 1.03 * levels + 0.06, atol=0.01)
    d = np.sign(np.diff(levels))
    assert np.array_equal(h.direction[1:], d) and h.direction[0] == 0
    assert h.positions.shape == (len(levels), 3, 3) and np.all(np.isfinite(h.positions))


def _cut(rec, t_end):
    k = rec.t <= t_end
    km = rec.mocap_t <= t_end
    return replace(rec, t=rec.t[k], y_a=rec.y_a[k], u_a=rec.u_a[k], mocap_t=rec.mocap_t[km],
                   tip=rec.tip[km], markers=rec.markers[km])


def test_bad_sweeps_are_refused_in_one_line(sweep):
    rec, nominal, _ = sweep
    cases = [
        (_cut(rec, 4 * 1.0), "no unloading"),                                  # loading only
        (replace(rec, tip=np.full_like(rec.tip, np.nan), markers=np.zeros((len(rec.mocap_t), 0, 3)),
                 marker_X=()), "no markers or tip"),
        (Recording(t=np.linspace(0, 5, 501), y_a=np.zeros((501, 1)), u_a=-np.linspace(0, 5, 501)[:, None],
                   mocap_t=np.linspace(0, 5, 501), tip=np.zeros((501, 3))), "holds"),  # a ramp: no holds
    ]
    for r, want in cases:
        with pytest.raises(InputError, match=want) as e:
            identify_sweep(nominal, r, basis=BASIS)
        assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="fit"):
        identify_sweep(nominal, rec, basis=BASIS, fit=("mu", "friction"))
    two = replace(rec, y_a=np.hstack([rec.y_a, rec.y_a]), u_a=np.hstack([rec.u_a, rec.u_a]))
    with pytest.raises(InputError, match=r"sweep.*2 tendon"):
        identify_sweep(nominal, two, basis=BASIS)


def test_cli_identify_sweep_refuses_mixed_data_and_stray_options(tmp_path, capsys):
    from tendoscope.cli import main

    for argv, want in ((["identify", "--fit", "mu", "--weights", "w.csv"], "--fit only with --sweep"),
                       (["identify", "--sweep", SWEEP, "--weights", "w.csv"], "weights"),
                       (["identify", "--sweep", SWEEP, "--initial", "gain=1"], "initial"),
                       (["identify", "--sweep", SWEEP, "--basis", "pod:dof=3"], "pod")):
        assert main(argv + ["--out", str(tmp_path / "out.toml")]) != 0
        err = capsys.readouterr().err.strip()
        assert want in err and "\n" not in err, err
    assert not os.listdir(tmp_path)


def test_geometry_key_ignores_calibration_and_presliding():
    """One model discretisation serves every calibration value (GVSModel.with_robot), and the
    new model reads the new values (pre-sliding into the friction states)."""
    from tendoscope.model.friction import FrictionStates
    from tendoscope.model.gvs import GVSModel
    from tendoscope.setups.prototype import prototype_robot

    a = prototype_robot(n_disks=3, friction="hysteretic", presliding=5e-4)
    t = replace(a.tendons[0], presliding=2e-3, compliance=1e-3, load_gain=1.1, load_offset=-0.2, mu=0.2)
    b = a.replace(tendons=(t,))
    assert a.geometry_key() == b.geometry_key()
    assert a.geometry_key() != prototype_robot(n_disks=3).geometry_key()    # capstan: another law
    m = GVSModel(a, "ky=1,ex=0").with_robot(b)
    assert m.robot.tendons[0].compliance == 1e-3
    assert np.all(FrictionStates(m).delta == 2e-3)
    assert np.all(FrictionStates(GVSModel(a, "ky=1,ex=0")).delta == 5e-4)


def test_sweep_calibration_recovers_the_plant_bench(tmp_path, capsys):
    """The whole command (default sweep basis) on a sweep of the independent plant: every identified value within
    TOLERANCE of the plant's truth, uncertainties reported, the unloading residual of the
    calibrated robot well below the input (capstan, ideal cell) file's, and the written robot
    file is what the estimators read."""
    import json

    from tendoscope.cli import main

    truth = load_robot(os.path.join(HERE, "sweep10-truth.toml"))
    out = tmp_path / "calibrated.toml"
    assert main(["identify", "--robot", os.path.join(HERE, "sweep10-nominal.toml"), "--sweep", SWEEP,
                 "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    cal = load_robot(str(out))
    t, c = truth.tendons[0], cal.tendons[0]
    assert c.friction == "hysteretic"
    for k, tol in TOLERANCE.items():
        p = d["parameters"][k]
        assert abs(p["value"] - getattr(t, k)) < tol, (k, p, getattr(t, k))
        assert getattr(c, k) == pytest.approx(p["value"], rel=1e-12)
        assert np.isfinite(p["sigma"]) and p["sigma"] > 0
    assert COMPLIANCE_RANGE[0] < c.compliance < COMPLIANCE_RANGE[1]
    assert d["basis"] == SWEEP_BASIS
    r = d["residuals"]
    assert r["identified"]["unloading"]["y_rms_m"] < 0.5 * r["input"]["unloading"]["y_rms_m"]
    assert r["identified"]["unloading"]["position_rms_m"] < r["input"]["unloading"]["position_rms_m"]


def test_statics_start_uses_the_calibrated_first_reading():
    """x0 = "statics" solves at the first reading corrected like every reading: a cell with gain
    1.03 and offset 0.06 N reading 1.09 N starts the observer at the equilibrium under 1 N."""
    from tendoscope.estimation.setup import ObserverSettings, build_observer
    from tendoscope.setups.prototype import prototype_robot
    from tendoscope.simulation.statics import solve_statics

    rob = prototype_robot(n_disks=3)
    rob = rob.replace(tendons=(replace(rob.tendons[0], load_gain=1.03, load_offset=0.06),))
    obs = build_observer(rob, ObserverSettings(basis="ky=1,ex=0", x0="statics"), (0.0, 0.0, -9.81),
                         u_a0=np.array([-1.09]))
    q1 = solve_statics(obs.model, [-1.0]).q
    q_raw = solve_statics(obs.model, [-1.09]).q
    assert np.allclose(obs.estimator.x[:obs.model.n], q1, atol=1e-9)
    assert not np.allclose(q1, q_raw, atol=1e-6)


def test_sweep_basis_follows_the_disk_kinks_and_shear():
    """The sweep fit's default basis gives the prototype's tendon length at 2.2 N within 0.2 mm
    of the converged disk reference (sections=disks:ky=4,ex=2,sz=2, which the independent plant
    converges to: benchmarks/plant_tendon_convergence.py); the static identification basis
    ky=5,ex=1 (no shear, one elongation polynomial) reels in over 1 mm less, the misfit an
    earlier sweep fit read as tendon stretch."""
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups.bases import REFERENCE_BASIS_PLANAR_DISKS
    from tendoscope.setups.prototype import IDENTIFY_BASIS, PROTOTYPE_GRAVITY, prototype_robot
    from tendoscope.simulation.statics import solve_statics

    rob = prototype_robot(n_disks=10)
    y = {}
    for b in (REFERENCE_BASIS_PLANAR_DISKS, SWEEP_BASIS, IDENTIFY_BASIS):
        m = GVSModel(rob, b, Loads(gravity=tuple(PROTOTYPE_GRAVITY)))
        q = solve_statics(m, [-1.0], raise_on_fail=True).q
        q = solve_statics(m, [-2.2], q0=q, raise_on_fail=True).q
        y[b] = float(m.tendons(q)[1][0])
    ref = y[REFERENCE_BASIS_PLANAR_DISKS]
    assert ref < -0.02                                         # reeled in by 21 mm
    assert abs(y[SWEEP_BASIS] - ref) < 2e-4                   # measured 0.09 mm
    assert y[IDENTIFY_BASIS] - ref > 1e-3                     # measured 1.26 mm less


def test_cli_identify_sweep_non_finite_fit_exits_3(tmp_path, capsys, monkeypatch):
    """A fit that ends in NaN exits with the non-finite code (3, tendoscope.cli.common
    EXIT_NONFINITE), one line, and writes no robot file (was a generic error, exit 2)."""
    from types import SimpleNamespace

    import tendoscope.experiment.identify_sweep as isw
    from tendoscope.cli import main
    from tendoscope.cli.common import EXIT_NONFINITE

    monkeypatch.setattr(isw, "identify_sweep", lambda *a, **k: SimpleNamespace(values=[0.1, float("nan")]))
    out = tmp_path / "out.toml"
    assert main(["identify", "--robot", os.path.join(HERE, "sweep10-nominal.toml"), "--sweep", SWEEP,
                 "--out", str(out)]) == EXIT_NONFINITE == 3
    err = capsys.readouterr().err.strip()
    assert "non-finite" in err and "identify --sweep" in err and "\n" not in err, err
    assert not out.exists()
