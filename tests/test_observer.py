"""SDRE observer: convergence on same-model data, agreement of the sampled-data
discretisation with a tight continuous integration, Riccati failure handling and the
PBH observability test."""

import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tendoscope.estimation.observability import observability_at, pbh_test
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.simulation.inputs import Waveform
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics

G = Loads(gravity=(0.0, 0.0, -9.81))


def plant_data(model, duration, waveform, dt=0.01):
    q0 = solve_statics(model, np.zeros(model.n_a)).q
    sim = simulate(model, duration, waveform, x0=np.r_[q0, 0 * q0], dt_out=dt, rtol=1e-8, atol=1e-10)
    assert sim.success
    return sim


@pytest.fixture(scope="module")
def one_tendon_case():
    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", G)
    sim = plant_data(m, 2.5, Waveform("sine", 1, 7.0, 5.0))
    return m, sim


def test_same_model_converges_from_large_error(one_tendon_case):
    m, sim = one_tendon_case
    obs = SDREObserver(m, x0=np.zeros(2 * m.n))
    run = obs.run(sim.t, sim.y_a, sim.u_a)
    err = np.linalg.norm(run.tip() - sim.tip, axis=1)
    assert np.all(np.isfinite(run.q)) and np.all(np.isfinite(run.qdot))
    assert err[0] > 0.03  # starts ~3.4 cm off (straight vs sagging rod)
    assert np.all(err[sim.t >= 2.0] < 1e-3)
    assert set(run.status) == {"ok"}


def test_three_tendon_7dof_converges():
    m = GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=0", G)
    sim = plant_data(m, 2.0, Waveform("circle", 3, 7.0, 5.0))
    x0 = np.zeros(2 * m.n)
    x0[m.basis.labels().index("kz0")] = 0.6
    run = SDREObserver(m, x0=x0).run(sim.t, sim.y_a, sim.u_a)
    err = np.linalg.norm(run.tip() - sim.tip, axis=1)
    assert err[0] > 0.05 and np.all(err[sim.t >= 1.5] < 1e-3)


def test_observer_discretisation_matches_continuous(one_tendon_case):
    """Frozen-coefficient exponential update at 100 Hz vs the continuous observer (16)
    integrated at rtol 1e-9 with the Riccati equation solved at every call; both see the
    same first-order-hold measurements. Stated tolerance: 0.5 mm on the tip estimate."""
    m, sim = one_tendon_case
    k = sim.t <= 1.0
    t, y, u = sim.t[k], sim.y_a[k], sim.u_a[k]
    obs = SDREObserver(m)
    run = obs.run(t, y, u)
    ref_obs = SDREObserver(m)
    ref_obs.update(t[0], y[0], u[0])  # initial gain for the continuous reference
    f = ref_obs.continuous_rhs(lambda s: np.array([np.interp(s, t, y[:, 0])]),
                               lambda s: np.array([np.interp(s, t, u[:, 0])]))
    ref = solve_ivp(f, (t[0], t[-1]), np.zeros(2 * m.n), t_eval=t, method="LSODA", rtol=1e-9, atol=1e-11)
    tip_ref = np.array([m.tip(x[: m.n])[0] for x in ref.y.T])
    diff = np.linalg.norm(run.tip() - tip_ref, axis=1)
    assert diff.max() < 5e-4
    # and the discretisation error shrinks with substeps
    run4 = SDREObserver(m, substeps=4).run(t, y, u)
    diff4 = np.linalg.norm(run4.tip() - tip_ref, axis=1)
    assert diff4.max() < 0.5 * diff.max()


def test_undetectable_pair_is_reported_not_nan():
    """One tendon in the x-z plane cannot see bending about z; with alpha above that
    mode's damping the shifted pair is not detectable: no stabilising Riccati solution."""
    m = GVSModel(preset("paper-1tendon"), "ky=0,kz=0", G)
    res = observability_at(m, np.zeros(2 * m.n), alpha=5.0)
    assert not res.observable and not res.detectable
    obs = SDREObserver(m, alpha=5.0)
    obs.update(0.0, [0.0], [0.0])
    with pytest.warns(RuntimeWarning, match="Riccati"):
        e = obs.update(0.01, [-1e-4], [-1.0])
    assert e.status == "no_gain" and np.all(np.isfinite(e.q)) and "t = 0.0100 s" in e.message
    # with alpha below the mode's decay rate it is detectable and the observer works
    assert observability_at(m, np.zeros(2 * m.n), alpha=1.0).detectable
    obs = SDREObserver(m, alpha=1.0)
    obs.update(0.0, [0.0], [0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert obs.update(0.01, [-1e-4], [-1.0]).status == "ok"


def test_gain_fallback_keeps_last_valid_gain():
    m = GVSModel(preset("paper-1tendon"), "ky=0,kz=0", G)
    obs = SDREObserver(m, alpha=1.0)
    obs.update(0.0, [0.0], [0.0])
    obs.update(0.01, [0.0], [0.0])
    K_ok = obs.K.copy()
    obs.alpha = 5.0  # make the next solves fail
    obs.riccati.alpha = 5.0
    with pytest.warns(RuntimeWarning):
        e = obs.update(0.02, [0.0], [0.0])
    assert e.status == "gain_fallback" and np.array_equal(obs.K, K_ok)


def test_pbh_on_constructed_systems():
    A = np.diag([-1.0, 2.0, 3.0])
    assert pbh_test(A, np.array([[1.0, 1.0, 1.0]])).observable
    r = pbh_test(A, np.array([[1.0, 1.0, 0.0]]))
    assert not r.observable and r.rank == 2 and abs(r.unobservable[0] - 3.0) < 1e-9
    assert not r.detectable
    r = pbh_test(A, np.array([[0.0, 1.0, 1.0]]))
    assert not r.observable and r.detectable  # only the stable mode is hidden


def test_update_rejects_bad_samples():
    from tendoscope.errors import InputError

    m = GVSModel(preset("paper-1tendon"), "ky=0", G)
    obs = SDREObserver(m)
    obs.update(0.0, [0.0], [0.0])
    for t, y, u in ((0.01, [np.nan], [0.0]), (0.01, [0.0, 0.0], [0.0]), (0.0, [0.0], [0.0])):
        with pytest.raises(InputError):
            obs.update(t, y, u)


def test_riccati_along_observer_trajectory_matches_scipy(one_tendon_case):
    """The warm-started solver on the real SDC matrices along a trajectory vs scipy."""
    from scipy.linalg import solve_continuous_are

    from tendoscope.estimation.riccati import RiccatiSolver
    from tendoscope.estimation.sdc import sdc_form

    m, sim = one_tendon_case
    n2 = 2 * m.n
    Q, R, alpha = 10 * np.eye(n2), 0.1 * np.eye(1), 1.0
    solver = RiccatiSolver(n2, 1, Q, R, alpha)
    for k in range(0, len(sim.t), 10):
        s = sdc_form(m, np.r_[sim.q[k], sim.qdot[k]], sim.u_a[k])
        res = solver.solve(s.A, s.C)
        ref = solve_continuous_are((s.A + alpha * np.eye(n2)).T, s.C.T, Q, R)
        assert res.ok
        assert np.linalg.norm(res.P - ref) <= 1e-8 * np.linalg.norm(ref)


def test_differential_riccati_variant(one_tendon_case):
    """The differential-Riccati variant also converges on the same scenario; its P stays
    symmetric positive definite and close to the algebraic solution once converged."""
    m, sim = one_tendon_case
    runs = {}
    for mode in ("algebraic", "differential"):
        obs = SDREObserver(m, riccati=mode)
        runs[mode] = (obs, obs.run(sim.t, sim.y_a, sim.u_a))
    for mode, (_obs, run) in runs.items():
        err = np.linalg.norm(run.tip() - sim.tip, axis=1)
        assert np.all(err[sim.t >= 2.0] < 1e-3), mode
    obs = runs["differential"][0]
    assert np.linalg.eigvalsh(obs.P).min() > 0
    from tendoscope.estimation.riccati import solve_filter_are
    from tendoscope.estimation.sdc import sdc_form

    s = sdc_form(m, obs.x, sim.u_a[-1])
    P_alg = solve_filter_are(s.A, s.C, obs.Q, obs.R, obs.alpha).P
    assert np.linalg.norm(obs.P - P_alg) < 0.5 * np.linalg.norm(P_alg)
