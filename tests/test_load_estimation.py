"""Unknown-load estimation (issue 10): the observability of a load matches a hand-derived
case, and on a simulated three-tendon run (13-DoF plant, 7-DoF estimators) with a constant
unknown tip force switched on and off, each observable component is estimated within 20 %
after 1 s of settling in every phase, and the tip error under load beats the observer
without load estimation. Plus the recording format's Fext columns and the CLI."""

import json
import math
import os

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.errors import InputError
from tendoscope.estimation.ekf import EKF
from tendoscope.estimation.load import LoadAugmentation, load_observability, parse_load_spec
from tendoscope.estimation.pbh import pbh_test
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.estimation.ukf import UKF
from tendoscope.experiment.recording import load_recording, save_recording
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.simulation.statics import solve_statics
from tendoscope.studies.loads import (
    LOAD_STEP_FORCE,
    LOAD_STEP_WINDOW,
    as_recording,
    load_step_run,
    observer_model,
    settled_mask,
)

G = (0.0, 0.0, -9.81)


def _arc_tip_derivative(R_tip, L):
    """Hand derivation: a constant-curvature arc of bending angle th in the x-z plane has
    its tip at L/th [sin th, 0, s (1 - cos th)] (s = +-1, the bending side), so
    d r_tip / d th = L [(th cos th - sin th), 0, s (th sin th - 1 + cos th)] / th^2, which
    tends to [0, 0, s L / 2] on the straight rod."""
    t = R_tip[:, 0]                      # tip tangent = [cos th, 0, s sin th]
    th = math.atan2(abs(t[2]), t[0])
    s = 1.0 if t[2] >= 0 else -1.0
    if th < 1e-8:
        return np.array([0.0, 0.0, s * L / 2])
    return L * np.array([th * math.cos(th) - math.sin(th), 0.0,
                         s * (th * math.sin(th) - 1 + math.cos(th))]) / th**2


@pytest.mark.parametrize("tension", [0.0, 2.0, 6.0])
def test_load_observability_matches_the_hand_derived_single_planar_tendon(tension):
    """One tendon, one constant-curvature mode (ky=0): a constant tip force F changes the
    tendon length at steady state through the generalised force (d r_tip/dq) . F only, so
    the load-to-tendon map O_w = Ba^T K^-1 Bw is a single row parallel to d r_tip / d th:
    F_y (perpendicular to the bending plane) is never observable, and only one combination
    of F_x, F_z is (at rest: F_z alone)."""
    robot = preset("paper-1tendon")
    m = GVSModel(robot, "ky=0", Loads(G))
    q = solve_statics(m, [-tension], raise_on_fail=True).q
    x = np.r_[q, np.zeros(m.n)]
    aug = LoadAugmentation(m)
    O = aug.output_map(x)
    assert O.shape == (1, 3)
    d = _arc_tip_derivative(m.tip(q)[1], robot.rod.L)
    cos = abs(O[0] @ d) / (np.linalg.norm(O[0]) * np.linalg.norm(d))
    assert cos == pytest.approx(1.0, abs=1e-9)
    assert abs(O[0, 1]) <= 1e-12 * np.abs(O).max()
    info = load_observability(m, x)
    assert info["rank"] == 1 and info["observable"][1] is False and sum(info["observable"]) == 1
    if tension == 0.0:
        assert info["observable"] == [False, False, True]
    # the augmented PBH test agrees: with all three components in the state, two modes at
    # lambda = alpha (the unobservable constant loads) fail; with the observable one, none
    full = LoadAugmentation(m, components=aug.labels)
    s = full.sdc(np.r_[x, np.zeros(3)])
    r = pbh_test(s.A, s.C, 1.0)
    assert r.rank == s.A.shape[0] - 2 and not r.detectable
    # (the load model decays at 1/tau, LOAD_CORRELATION_TIME: the shifted modes sit at alpha - 1/tau)
    assert all(abs(z - (1.0 - full.leak)) < 1e-6 for z in r.unobservable)
    s1 = aug.sdc(np.r_[x, np.zeros(aug.n_w)])
    assert pbh_test(s1.A, s1.C, 1.0).detectable


# --------------------------------------------------------------------------- load-step run


@pytest.fixture(scope="module")
def load_run():
    return load_step_run()


@pytest.fixture(scope="module")
def load_results(load_run):
    r = load_run
    m = observer_model()
    out = {}
    for name, make in [("sdre", lambda a: SDREObserver(m, load=a)), ("ekf", lambda a: EKF(m, load=a)),
                       ("ukf", lambda a: UKF(m, load=a))]:
        out[name] = make(None).run(r.t, r.y_a, r.u_a)
        out[name + "+load"] = make(LoadAugmentation(m)).run(r.t, r.y_a, r.u_a)
    return out


@pytest.mark.parametrize("name", ["sdre", "ekf", "ukf"])
def test_unknown_tip_force_is_estimated_within_20_percent(load_run, load_results, name):
    run = load_results[name + "+load"]
    assert set(run.status) == {"ok"}
    F = np.asarray(LOAD_STEP_FORCE)
    assert run.load_labels == ["Fx@0.25m", "Fy@0.25m", "Fz@0.25m"]
    # Fx acts on the tendons only through elongation (50x weaker): held at zero, flagged
    assert run.load_status == ["unobservable", "estimated", "estimated"]
    assert np.all(run.load[:, 0] == 0.0)
    settled = settled_mask(load_run.t)
    on = (load_run.t >= LOAD_STEP_WINDOW[0]) & (load_run.t < LOAD_STEP_WINDOW[1])
    for i in (1, 2):
        err = np.abs(run.load[settled, i] - load_run.force[settled, i])
        assert err.max() <= 0.2 * abs(F[i]), (name, i, err.max())
        assert np.all(np.sign(run.load[settled & on, i]) == np.sign(F[i]))


def test_tip_error_under_load_beats_the_observer_without_load_estimation(load_run, load_results):
    t = load_run.t
    during = (t >= LOAD_STEP_WINDOW[0] + 1.0) & (t < LOAD_STEP_WINDOW[1])

    def err(run):
        return float(np.mean(np.linalg.norm(run.tip()[during] - load_run.tip[during], axis=1)))

    e0, e1 = err(load_results["sdre"]), err(load_results["sdre+load"])
    assert e1 < 0.5 * e0, (e0, e1)


# --------------------------------------------------------------------------- format and CLI


@pytest.fixture(scope="module")
def load_csv(load_run, tmp_path_factory):
    p = tmp_path_factory.mktemp("loads") / "loadstep.csv"
    save_recording(p, as_recording(load_run))
    return p


def test_recording_fext_columns_round_trip(load_run, load_csv, tmp_path):
    rec = load_recording(load_csv, 3)
    assert rec.has_load_truth
    assert np.allclose(rec.load_truth, load_run.force, atol=1e-5)
    assert np.allclose(rec.load_truth_t, load_run.t)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,y1,u1,Fext_x,Fext_y\n0,0,0,0,0\n0.01,0,0,0,0\n")
    with pytest.raises(InputError, match="Fext_z"):
        load_recording(bad, 1)
    plain = tmp_path / "plain.csv"
    plain.write_text("t,y1,u1\n0,0,0\n0.01,0,0\n")
    assert not load_recording(plain, 1).has_load_truth


@pytest.mark.parametrize("estimator", ["sdre", "ukf"])
def test_cli_estimate_with_load(load_csv, tmp_path, capsys, estimator):
    out = tmp_path / f"est-{estimator}.csv"
    rc = main(["estimate", str(load_csv), "--robot", "paper-3tendon", "--basis", "ky=2,kz=2,ex=0",
               "--load", "tip", "--estimator", estimator, "--out", str(out), "--json", "--no-progress"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["estimator"] == estimator and d["load_status"] == ["unobservable", "estimated", "estimated"]
    assert 0 < d["mean_load_error_N"] < 0.2 * np.linalg.norm(LOAD_STEP_FORCE)
    text = out.read_text().splitlines()
    head = next(line for line in text if not line.startswith("#")).split(",")
    assert head[-3:] == ["load_x", "load_y", "load_z"]
    assert any(line.startswith("# load status: load_x=unobservable") for line in text)


def test_streamed_load_errors_equal_the_in_memory_ones(load_csv, tmp_path):
    """The recording read block by block (blocks of 97 rows) with the load estimated: the
    same load errors at the Fext ground truth and the same estimates file (issue 20)."""
    from tendoscope.experiment.evaluation import estimate_recording, write_estimates
    from tendoscope.experiment.streamed import estimate_file

    robot = preset("paper-3tendon")
    opts = {"basis": "ky=1,kz=1,ex=0", "load_points": [robot.rod.L]}
    rec = load_recording(load_csv, 3, robot_length=robot.rod.L, warn=False)
    ref = estimate_recording(rec, robot, keep=False, spool=True, **opts)
    got = estimate_file(load_csv, robot, spool=True, block=97, recording_options={"robot_length": robot.rod.L},
                        **opts)
    assert ref.load_error is not None and len(ref.load_error) > 100
    assert np.array_equal(got.load_error, ref.load_error) and np.array_equal(got.load_truth_t, ref.load_truth_t)
    a, b = ref.summary(), got.summary()
    for k in ("wall_time_s", "real_time_ratio"):
        a.pop(k), b.pop(k)
    assert a == b
    write_estimates(tmp_path / "ref.csv", ref)
    write_estimates(tmp_path / "got.csv", got)
    keep = [ln for ln in (tmp_path / "ref.csv").read_text().splitlines() if not ln.startswith("# real_time_ratio")]
    assert keep == [ln for ln in (tmp_path / "got.csv").read_text().splitlines()
                    if not ln.startswith("# real_time_ratio")]


@pytest.mark.parametrize("argv, field", [
    (["--load", "middle"], "load"),
    (["--load", "X=0.9"], "load.X"),
    (["--load-noise", "1"], "load-noise"),
    (["--load", "tip", "--load-noise", "-1"], "load-noise"),
    (["--estimator", "ekf", "--Q", "5"], "Q"),
    (["--measurement-noise", "1e-4"], "measurement-noise"),
    (["--estimator", "ukf", "--measurement-noise", "0"], "measurement-noise"),
])
def test_cli_estimate_load_errors(load_csv, capsys, argv, field):
    rc = main(["estimate", str(load_csv), "--robot", "paper-3tendon", "--basis", "ky=1,kz=1,ex=0",
               "--no-progress"] + argv)
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"tendoscope: error: {field}"), err


def test_cli_observability_reports_load_components(capsys):
    assert main(["observability", "--robot", "paper-1tendon", "--basis", "ky=1,kz=1", "--load", "tip",
                 "--levels", "1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["load_observable_somewhere"]["Fy@0.25m"] is False       # perpendicular to the bending plane
    assert d["states"][0]["load"]["observable"] == [False, False, True]
    assert all(s["load"]["augmented_detectable"] for s in d["states"])


def test_parse_load_spec():
    assert parse_load_spec("tip", 0.25) == 0.25
    assert parse_load_spec("X=0.1", 0.25) == 0.1
    for bad in ("Y=0.1", "X=abc", "X=-1"):
        with pytest.raises(InputError):
            parse_load_spec(bad, 0.25)


# --------------------------------------------------------------------------- independent plant

PLANT_LOAD_STEP = os.path.join(os.path.dirname(__file__), "data", "plant", "load_step.csv")


def test_load_estimation_on_the_independent_pyelastica_plant():
    """The load-step run recorded from the PyElastica plant (tests/data/plant/load_step.csv,
    made by ``tendoscope.studies.loads.elastica_load_step()``: a discrete Cosserat rod, 20
    elements, the paper's sensors). The 7-DoF SDRE with load estimation finds the unknown
    tip force: its mean over the settled load phase is within 25 % of the applied one in
    each observable component (the reduced model's compliance differs from the plant's;
    docs/estimators.md), the load-free phases read near zero, and the tip error under load
    is a quarter of that without load estimation."""
    rec = load_recording(PLANT_LOAD_STEP, 3, warn=False)   # load-cell noise clips a few forces
    assert rec.has_load_truth and "PyElastica" in rec.metadata["source"]
    m = observer_model()
    t = rec.t
    F = np.asarray(LOAD_STEP_FORCE)
    plain = SDREObserver(m).run(t, rec.y_a, rec.u_a)
    run = SDREObserver(m, load=LoadAugmentation(m)).run(t, rec.y_a, rec.u_a)
    settled = settled_mask(t)
    on = (t >= LOAD_STEP_WINDOW[0]) & (t < LOAD_STEP_WINDOW[1])
    for i in (1, 2):
        # the detectability-aware load model (issue 19): 8 % (Fy), 14 % (Fz) low
        assert np.mean(run.load[settled & on, i]) == pytest.approx(F[i], rel=0.25)
        assert np.max(np.abs(run.load[settled & ~on, i])) < 0.25 * abs(F[i])
    during = (t >= LOAD_STEP_WINDOW[0] + 1.0) & on

    def err(r):
        return float(np.mean(np.linalg.norm(r.tip()[during] - rec.truth_tip[during], axis=1)))

    assert err(run) < 0.25 * err(plain)   # 8.3 mm against 54 mm


def test_moments_and_several_points_run_through_the_estimators(load_run):
    """Python API: a force and a moment at two points; at most one observable component per
    tendon is kept, the rest held at zero, and the estimators run on the load-step data."""
    m = observer_model()
    aug = LoadAugmentation(m, points=[m.L / 2, m.L], moment=True)
    assert len(aug.labels) == 12 and aug.labels[3] == "Mx@0.125m"
    assert 1 <= aug.n_w <= m.n_a and aug.status.count("estimated") == aug.n_w
    for cls in (SDREObserver, EKF, UKF):
        run = cls(m, load=LoadAugmentation(m, points=[m.L / 2, m.L], moment=True)).run(
            load_run.t[:50], load_run.y_a[:50], load_run.u_a[:50])
        assert run.load.shape == (50, 12) and np.all(np.isfinite(run.load))
        held = [j for j, s in enumerate(run.load_status) if s == "unobservable"]
        assert np.all(run.load[:, held] == 0.0)


# --------------------------------------------------------------------------- registry and live


def test_registry_builds_the_filters_and_refuses_unknown_options():
    """EKF/UKF (and SDRE with a load) come from tendoscope.estimation.registry, the one plug-in
    point of estimate, live and sweeps; an option an estimator does not take is an error."""
    from tendoscope.estimation import registry

    m = observer_model()
    assert {"sdre", "ekf", "ukf"} <= set(registry.names())
    ekf = registry.make_estimator("ekf", m, None, Q=10.0, R=0.1, alpha=1.0, substeps=1,
                                  load_points=[m.L], measurement_noise=1e-4)
    assert isinstance(ekf, EKF) and ekf.load is not None and np.allclose(np.diag(ekf.R), 1e-8)
    sdre = registry.make_estimator("sdre", m, None, load_points=[m.L], load_noise=5.0)
    assert isinstance(sdre, SDREObserver) and sdre.nx == 2 * m.n + sdre.load.n_w
    assert isinstance(registry.make_estimator("ukf", m, None), UKF)
    with pytest.raises(InputError, match="measurement_noise"):
        registry.make_estimator("sdre", m, None, measurement_noise=1e-4)
    with pytest.raises(InputError, match="load_noise"):
        registry.make_estimator("ukf", m, None, load_noise=1.0)


def test_live_ekf_with_load_equals_batch(load_run, load_csv, monkeypatch, capsys):
    """`tendoscope live --estimator ekf --load tip` on the load-step recording gives the batch
    estimates of `tendoscope estimate` (same build_observer) with the load in each record."""
    import io
    import sys

    from tendoscope.experiment.evaluation import estimate_recording

    K = 120
    lines = open(load_csv, encoding="utf-8").read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join(lines[:head + 1 + K]) + "\n"))
    argv = ["live", "--robot", "paper-3tendon", "--basis", "ky=2,kz=2,ex=0", "--gravity", "0,0,-9.81",
            "--estimator", "ekf", "--load", "tip", "--json"]
    assert main(argv) == 0
    recs = [json.loads(s) for s in capsys.readouterr().out.splitlines()]
    rec = load_recording(load_csv, 3)
    rec.t, rec.y_a, rec.u_a = rec.t[:K], rec.y_a[:K], rec.u_a[:K]
    rep = estimate_recording(rec, observer_model(), estimator="ekf", load_points=[0.25])
    assert len(recs) == K
    assert np.allclose([r["q"] for r in recs], rep.q, rtol=0, atol=1e-12)
    assert np.allclose([r["load"] for r in recs], rep.load, rtol=0, atol=1e-12)
    assert recs[-1]["load"][0] == 0.0 and abs(recs[-1]["load"][2]) > 0   # Fx unobservable, Fz estimated


def test_fext_columns_next_to_tip_and_markers(tmp_path):
    """The optional Fext triple is read after the tip and the markers without mixing them up,
    is not checked as a position (forces may exceed the position limit), and survives
    save_recording."""
    p = tmp_path / "mixed.csv"
    p.write_text("# markers: 0.1\n"
                 "t,y1,u1,Fext_x,tip_x,tip_y,tip_z,m1_x,m1_y,m1_z,Fext_y,Fext_z\n"
                 "0,0,-0.1,5,0.25,0,-0.01,0.1,0,0,0,-7\n"
                 "0.01,0,-0.1,,,,,,,,,\n"
                 "0.015,,,1,,,,,,,2,3\n"
                 "0.02,0,-0.1,,0.24,0,-0.02,,,,,\n")
    rec = load_recording(p, 1, robot_length=0.25)
    assert np.allclose(rec.mocap_t, [0, 0.015, 0.02])
    assert np.allclose(rec.fext[0], [5, 0, -7]) and np.allclose(rec.fext[1], [1, 2, 3])
    assert np.all(np.isnan(rec.fext[2])) and np.isnan(rec.tip[1, 0]) and np.allclose(rec.tip[2], [0.24, 0, -0.02])
    assert np.allclose(rec.markers[0, 0], [0.1, 0, 0]) and np.all(np.isnan(rec.markers[1:, 0]))
    assert np.allclose(rec.load_truth_t, [0, 0.015])
    save_recording(tmp_path / "again.csv", rec)
    back = load_recording(tmp_path / "again.csv", 1, robot_length=0.25)
    assert np.allclose(back.fext, rec.fext, equal_nan=True) and np.allclose(back.tip, rec.tip, equal_nan=True)
    assert np.allclose(back.markers, rec.markers, equal_nan=True)


def test_load_decay_is_detectability_aware():
    """The load model decays at 1/tau only along load directions the tendons do not see
    (the unobservable Fx of the three-tendon rod, and Fy of the planar single tendon) and at
    1/tau_observed along the observed ones (steady-state bias of a constant load about
    1 / (1 + alpha tau_observed)); the SDRE's alpha shift acts on the observed part only."""
    from tendoscope.estimation.load import LOAD_CORRELATION_TIME, LOAD_CORRELATION_TIME_OBSERVED

    m = observer_model()
    full = LoadAugmentation(m, components=["Fx@0.25m", "Fy@0.25m", "Fz@0.25m"])
    x = np.zeros(full.nx)
    Lam = full.leak_matrix(x)
    np.testing.assert_allclose(Lam, Lam.T, atol=1e-15)
    ev = np.sort(np.linalg.eigvalsh(Lam))
    # Fx: static gain about 1/50 of the lateral ones, inside the weak band (phi of order 1)
    assert ev[-1] > 0.5 / LOAD_CORRELATION_TIME
    np.testing.assert_allclose(ev[:2], 1.0 / LOAD_CORRELATION_TIME_OBSERVED, rtol=0.01)
    s = full.sdc(x)
    np.testing.assert_allclose(-s.A[2 * m.n:, 2 * m.n:], Lam, atol=1e-15)
    W = full.weak_projector()
    assert np.linalg.eigvalsh(W)[-1] > 0.99 and abs(np.trace(W) - 1.0) < 0.01


def test_sdre_load_shift_takes_up_a_load_step_where_readings_outnumber_the_load():
    """Issue 19: a load state has no dynamics of its own, so the SDRE's decay shift on it sets
    how fast a load step is taken up. With three tendon readings and two estimated components
    the shift is SDRE_LOAD_ALPHA: in the frozen closed loop ``e' = (A - K C) e`` of the
    augmented observer the two load poles (the real ones) are left of -SDRE_LOAD_ALPHA (about
    -2 SDRE_LOAD_ALPHA; -2.9/s at the paper's alpha = 1), an initial load error of 0.1 N is
    down to 13 % after 0.1 s (80 % at alpha = 1; the rest passes into the lightly damped
    bending modes and decays with them), every pole is left of -alpha, and with one reading
    per load component (one tendon, one component) there is no shift on the load (issue 19,
    item 5), and for the load-cell offset the shift stays alpha."""
    import scipy.linalg

    from tendoscope.estimation import registry
    from tendoscope.setups.observers import SDRE_ALPHA, SDRE_LOAD_ALPHA

    m = observer_model()
    n2 = 2 * m.n

    def closed_loop(obs, t=0.1):
        K, s, res = obs.gain(obs.x, np.full(m.n_a, 1.0))
        assert res.ok
        Acl = s.A - K @ s.C
        ev = np.linalg.eigvals(Acl)
        assert ev.real.max() < -obs.alpha
        real = np.sort(ev.real[np.abs(ev.imag) <= 1e-9 * np.abs(ev)])[::-1]
        e0 = np.zeros(obs.nx)
        e0[n2:] = 0.1
        return real[:2], float(np.linalg.norm((scipy.linalg.expm(Acl * t) @ e0)[n2:]) / np.linalg.norm(e0))

    fast = SDREObserver(m, load=LoadAugmentation(m))
    assert fast.load.n_w == 2 and fast.load_alpha == SDRE_LOAD_ALPHA
    poles, left = closed_loop(fast)
    assert np.all(poles < -SDRE_LOAD_ALPHA) and left < 0.2
    poles, left = closed_loop(SDREObserver(m, load=LoadAugmentation(m), load_alpha=SDRE_ALPHA))
    assert np.all(poles > -0.5 * SDRE_LOAD_ALPHA) and left > 0.7
    one = GVSModel(preset("paper-1tendon"), "ky=2,ex=0", Loads(G))
    # one reading per load component: no shift at all on the load (tests/test_load_prior.py)
    assert SDREObserver(one, load=LoadAugmentation(one)).load_alpha == 0.0
    assert registry.make_estimator("sdre", m, None, offset_drift=0.1).load_alpha == SDRE_ALPHA
    with pytest.raises(InputError, match="load_alpha"):
        SDREObserver(m, load=LoadAugmentation(m), load_alpha=-1.0)


def test_default_sdre_with_load_meets_the_bar_on_the_pyelastica_load_step():
    """Issue 19, item 6: `tendoscope estimate load_step.csv --robot paper-3tendon --load tip`
    (the default SDRE on the default multi-tendon basis, fitted at run time) on the
    independent PyElastica load-step recording: mean tip error below the 8 mm bar over the
    whole run (5.1 mm; 9.9 mm with the paper's alpha on the load, the EKF 2.9 mm)."""
    from tendoscope.estimation.setup import ObserverSettings
    from tendoscope.experiment.evaluation import estimate_recording

    robot = preset("paper-3tendon")
    rec = load_recording(PLANT_LOAD_STEP, 3, warn=False)
    rep = estimate_recording(rec, robot, ObserverSettings(load_points=[robot.rod.L]), gravity=rec.gravity)
    s = rep.summary()
    assert s["status_counts"] == {"ok": rec.n_samples}
    assert s["mean_tip_error_m"] < 8e-3
