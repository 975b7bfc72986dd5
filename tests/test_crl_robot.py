"""The shipped crl-tdcr robot (issue 17): resolvable by name, its disks and holes as described,
and, on the CRL development subset (skipped where absent: the dataset has no licence and is
not shipped), its free-vibration frequency (the identification target) and a quantity it was
NOT fitted to: the tension-driven statics at the sweep extremes of a dynamic run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from crl_data import DATA, RUNS, needs_data  # noqa: E402,F401 (tests/crl_data.py)

from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.setups import crl as C
from tendoscope.setups import resolve_robot
from tendoscope.simulation.statics import load_jacobian, solve_statics


@pytest.fixture(scope="module")
def robot():
    return resolve_robot("crl-tdcr")


def test_crl_robot_as_described(robot):
    assert robot.name == "crl-tdcr" and robot.n_tendons == 4
    assert robot.rod.L == C.CRL_LENGTH and float(robot.rod.r(0.2)) == C.CRL_ROD_RADIUS
    assert robot.disks.X[1:] == pytest.approx(C.CRL_DISK_X)
    m_rod = robot.rod.rho * math.pi * C.CRL_ROD_RADIUS**2 * C.CRL_LENGTH
    assert m_rod + robot.disks.total_mass == pytest.approx(C.CRL_MASS, rel=1e-3)
    assert loads_robot(dump_robot(robot), default_name="x") == robot


def test_free_vibration_frequency(robot):
    """The hanging robot's first bending frequency, from the GVS mass matrix (with the disks)
    and the stiffness linearised about the hanging equilibrium (elastic minus load Jacobian),
    is the measured 1.421 Hz (the identification used an independent Rayleigh-Ritz model)."""
    m = GVSModel(robot, "ky=4", Loads(gravity=C.CRL_GRAVITY))
    q = solve_statics(m, np.zeros(4), raise_on_fail=True).q
    M = m.evaluate(q, 0 * q).M
    Keff = m.elastic_force_jacobian(q) - load_jacobian(m, q)
    f = math.sqrt(min(np.linalg.eigvals(np.linalg.solve(M, Keff)).real)) / (2 * math.pi)
    assert f == pytest.approx(1.421, rel=0.01)
    # without the disks' inertia (weight kept as a load) the frequency would be far off
    assert m.disk_mass > 0.5 * m.mass


@needs_data
def test_statics_at_sweep_extremes_not_fitted(robot, tmp_path):
    """Tension-driven statics (measured tensions in, no length readings) at the 12 slowest
    tip samples of plane_x_angle_150_speed_1 with the tip > 5 cm out: mean error below 30 mm
    (the dataset authors' forward model: 16.5 mm mean over the whole run; measured here
    20.8 mm; the extremes carry the largest friction hysteresis)."""
    from tendoscope.experiment import crl

    rec = crl.to_recording(crl.read_run(DATA / "20260127" / "plane_x_angle_150_speed_1"),
                           mocap_delay=0.05).recording
    g = np.all(np.isfinite(rec.tip), axis=1)
    t, tip = rec.mocap_t[g], rec.tip[g]
    v = np.linalg.norm(np.gradient(tip, t, axis=0), axis=1)
    ok = np.where(np.linalg.norm(tip[:, 1:], axis=1) > 0.05)[0]
    idx = ok[np.argsort(v[ok])[:12]]
    m = GVSModel(robot, "ky=4,kz=4", Loads(gravity=C.CRL_GRAVITY))
    err = []
    for i in idx:
        k = int(np.argmin(abs(rec.t - t[i])))
        st = solve_statics(m, rec.u_a[k], raise_on_fail=True)
        err.append(np.linalg.norm(m.tip(st.q)[0] - tip[i]))
    assert np.mean(err) < 0.030 and np.max(err) < 0.060


def test_crl_observer_defaults(robot):
    """crl-tdcr's own SDRE decay shift (setups.observers.ROBOT_OBSERVER_DEFAULTS) fills only
    what the user left unset, and never reaches the Kalman filters or other robots."""
    from tendoscope.estimation.setup import ObserverSettings, with_robot_defaults
    from tendoscope.setups import preset
    from tendoscope.setups.observers import SDRE_ALPHA

    s = with_robot_defaults(ObserverSettings(), robot)
    assert s.alpha == 10.0 and s.record()["alpha"] == 10.0
    assert with_robot_defaults(ObserverSettings(alpha=1.0), robot).alpha == 1.0
    assert with_robot_defaults(ObserverSettings(estimator="ekf"), robot).alpha is None
    assert with_robot_defaults(ObserverSettings(), preset("prototype")).alpha is None
    assert ObserverSettings().record()["alpha"] == SDRE_ALPHA


def test_crl_default_basis(robot):
    """crl-tdcr's own bases, chosen by measured accuracy on the development runs
    (docs/real-robot.md): pod:dof=5 for the SDRE, pod:dof=4 for the filters; other robots keep
    the one by tendon count."""
    from tendoscope.setups import preset
    from tendoscope.setups.observers import DEFAULT_OBSERVER_BASIS_MULTI, observer_basis

    assert observer_basis(robot) == observer_basis(robot, "sdre") == "pod:dof=5"
    assert observer_basis(robot, "ekf") == observer_basis(robot, "ukf") == "pod:dof=4"
    assert observer_basis(preset("paper-3tendon")) == DEFAULT_OBSERVER_BASIS_MULTI
