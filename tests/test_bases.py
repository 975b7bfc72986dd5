"""Strain-basis families (issue 8): compliance weighting, piecewise sections, fitted POD bases.

Independent references: closed-form small-deflection beam solutions (scipy ``quad``), the
exact shape of piecewise-constant curvature, and a shooting solution of the Cosserat statics
with disk forces (``tests/cosserat_shooting.py``: scipy ``solve_ivp`` + Newton, no
tendoscope numerics), shipped with its generator (``python tests/cosserat_shooting.py``,
a few minutes) at 1, 3 and 7 N in ``tests/data/disk_shooting_prototype.json``.
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad

from tendoscope.errors import InputError
from tendoscope.model.basis import StrainBasis, compliance_profiles
from tendoscope.model.fitted_basis import FittedBasis
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY
from tendoscope.simulation.statics import solve_statics

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from cosserat_shooting import REFERENCE_FILE  # noqa: E402


def ramp(model, tensions, step=0.5):
    """Statics by load continuation in ``step`` [N] increments of tendon 1 (the branch the
    shooting solver follows); tip positions [m] at ``tensions``."""
    q = np.zeros(model.n)
    out, T = {}, 0.0
    for target in sorted(tensions):
        while T < target - 1e-12:
            T = min(target, T + step)
            q = solve_statics(model, -T * np.eye(model.n_a)[0], q0=q, raise_on_fail=True).q
        out[target] = model.tip(q)[0] if target > 0 else model.tip(
            solve_statics(model, np.zeros(model.n_a), raise_on_fail=True).q)[0]
    return out


# --------------------------------------------------------------------------- parsing


@pytest.mark.parametrize("spec", ["compliance:ky=1,ex=0", "sections=4:ky=4,ex=2",
                                  "compliance:chebyshev:sections=disks:ky=2,ex=1", "ky=3,ex=0"])
def test_spec_round_trip(spec):
    b = StrainBasis.parse(spec)
    assert b.spec == spec
    assert StrainBasis.parse(b.spec) == b


@pytest.mark.parametrize("spec,field", [("sections=0:ky=1", "basis.sections"),
                                        ("sections=x:ky=1", "basis.sections"),
                                        ("foo:ky=1", "basis family"),
                                        ("compliance:compliance:ky=1", "basis prefix"),
                                        ("/nonexistent/b.json", "basis")])
def test_parse_errors(spec, field):
    with pytest.raises(InputError) as e:
        StrainBasis.parse(spec)
    assert e.value.field == field


def test_robot_bound_bases():
    with pytest.raises(InputError, match="disk-guided"):
        GVSModel(preset("paper-1tendon"), "sections=disks:ky=2")
    with pytest.raises(InputError, match="bound to a robot"):
        StrainBasis.parse("compliance:ky=1").evaluate([0.1], 0.25)
    m = GVSModel(preset("prototype"), "sections=disks:ky=2,ex=0")
    assert m.n == 10 * 4 and m.basis.labels()[:4] == ["ky0.s1", "ky1.s1", "ky2.s1", "ky0.s2"]


# --------------------------------------------------------------------------- compliance


def test_compliance_profile_is_normalised_inverse_stiffness():
    rod = preset("paper-1tendon").rod
    X = np.array([0.0, 0.1, 0.25])
    w = compliance_profiles(rod, X)
    for col, p in ((1, 4), (3, 2)):
        mean = quad(lambda x, p=p: rod.r(x) ** -p, 0, rod.L)[0] / rod.L
        np.testing.assert_allclose(w[:, col], rod.r(X) ** -p / mean, rtol=1e-10)


def _beam_tip_deflection(rod, moment):
    """Euler-Bernoulli small-deflection tip deflection int kappa (L - X) dX, kappa = M / EI."""
    def kappa(x):
        return moment(x) / (rod.E * np.pi * rod.r(x) ** 4 / 4)
    return quad(lambda x: kappa(x) * (rod.L - x), 0, rod.L, epsabs=0, epsrel=1e-12, limit=200)[0]


def test_compliance_degree1_is_exact_for_a_tendon_on_a_taper():
    """Small tension T on a surface tendon: the section moment is T |d x t| = T r / sqrt(1 + r'^2)
    (hole d = r e_z, tendon tangent t along (1, 0, r')), so the curvature T r / (E I), up to the
    constant factor, is in the span of compliance:ky=1 but not of plain Legendre ky=1."""
    robot = preset("paper-1tendon")
    rod = robot.rod
    T = 2e-4
    ref = _beam_tip_deflection(rod, lambda x: T * rod.r(x) / np.sqrt(1 + rod.dr(x) ** 2))
    errs = {}
    for spec in ("compliance:ky=1,ex=0", "ky=1,ex=0", "ky=3,ex=0"):
        m = GVSModel(robot, spec)
        z = m.tip(solve_statics(m, [-T], raise_on_fail=True).q)[0][2]
        errs[spec] = abs(z - ref) / ref
    assert errs["compliance:ky=1,ex=0"] < 2e-5          # geometric nonlinearity ~ (z/L)^2
    assert errs["ky=1,ex=0"] > 0.05 and errs["ky=3,ex=0"] > 1e-3


def test_compliance_degree4_is_exact_for_gravity_on_a_taper():
    """Small gravity: M(X) = int_X^L rho g A(s) (s - X) ds is a quartic in X for a linear
    taper, so compliance:ky=4 holds the exact curvature."""
    robot = preset("paper-1tendon")
    rod = robot.rod
    g = 1e-3 * 9.81

    def Mg(x):
        return quad(lambda s: rod.rho * g * np.pi * rod.r(s) ** 2 * (s - x), x, rod.L, epsrel=1e-13)[0]

    ref = _beam_tip_deflection(rod, Mg)
    errs = {}
    for spec in ("compliance:ky=4,ex=0", "ky=4,ex=0"):
        m = GVSModel(robot, spec, Loads(gravity=(0.0, 0.0, -g)))
        z = m.tip(solve_statics(m, [0.0], raise_on_fail=True).q)[0][2]
        errs[spec] = abs(-z - ref) / ref
    assert errs["compliance:ky=4,ex=0"] < 1e-4
    assert errs["ky=4,ex=0"] > 20 * errs["compliance:ky=4,ex=0"]


# --------------------------------------------------------------------------- sections


def test_sections_quadrature_and_jumps():
    """Gauss points per section, joints are nodes, and piecewise-constant curvature gives the
    exact circular-arc chain (the Magnus steps never straddle a jump)."""
    robot = preset("paper-1tendon")
    L = robot.rod.L
    m = GVSModel(robot, "sections=3:ky=0")
    b = np.linspace(0, L, 4)
    assert all(np.min(abs(m.X - x)) < 1e-15 for x in b)
    for a, c in zip(b[:-1], b[1:], strict=True):
        inside = (m.X > a) & (m.X < c)
        assert np.sum(inside & (m.W > 0)) == m.n_gauss
        assert abs(np.sum(m.W[inside]) - (c - a)) < 1e-15
    q = np.array([1.0, -2.0, 0.5])     # bending angles per unit 1/L: kappa = q / L
    kap = q / L
    th, x, z = 0.0, 0.0, 0.0
    for k, h in zip(kap, np.diff(b), strict=True):   # arc chain, rotation about y (z -> -x)
        x += (np.sin(th + k * h) - np.sin(th)) / k
        z += (np.cos(th + k * h) - np.cos(th)) / k
        th += k * h
    tip = m.tip(q)[0]
    np.testing.assert_allclose(tip, [x, 0.0, z], atol=1e-12)
    Xs, rs = m.shape(q, n_stations=8)      # stations that do not fall on the joints
    np.testing.assert_allclose(rs[-1], [x, 0.0, z], atol=1e-12)
    assert len(Xs) == 8 and abs(Xs[-1] - L) < 1e-15


@pytest.fixture(scope="module")
def shooting_reference():
    return json.loads((HERE / REFERENCE_FILE).read_text())


def test_disk_sections_match_shooting_1_3_7N(shooting_reference):
    """The converged reference for disk-guided robots: within 0.5 mm at the tip and 1 % in
    the deflection (z here) of the shooting solution under 1-7 N with gravity."""
    robot = preset("prototype").with_law("linear")    # the shooting solver's law
    d = shooting_reference
    Xs = np.array(d["stations_m"])
    m = GVSModel(robot, "sections=disks:ky=4,ex=2", Loads(gravity=PROTOTYPE_GRAVITY), extra_points=Xs)
    idx = [m.node_index(x) for x in Xs]
    q = np.zeros(m.n)
    T = 0.0
    for sol in d["solutions"]:
        while T < sol["tension_N"] - 1e-12:
            T = min(sol["tension_N"], T + 0.5)
            q = solve_statics(m, [-T], q0=q, raise_on_fail=True).q
        r = m.pose(q)[1]
        ref = np.array(sol["centreline_m"])
        assert np.linalg.norm(r[-1] - np.array(sol["tip_m"])) < 5e-4
        assert np.max(np.abs(r[idx, 2] - ref[:, 2])) < 0.01 * np.max(np.abs(ref[:, 2]))
        assert np.max(np.linalg.norm(r[idx] - ref, axis=1)) < 5e-4


# --------------------------------------------------------------------------- fitted


@pytest.fixture(scope="module")
def fitted_prototype(tmp_path_factory):
    from tendoscope.simulation.basis_fit import fit_pod_basis

    fb = fit_pod_basis(preset("prototype").with_law("linear"), 3, 7.0, PROTOTYPE_GRAVITY)
    path = tmp_path_factory.mktemp("basis") / "proto3.json"
    fb.save(path)
    return fb, path


def test_fitted_basis_file_and_energy(fitted_prototype):
    fb, path = fitted_prototype
    fb2 = StrainBasis.parse(str(path))
    assert isinstance(fb2, FittedBasis) and fb2.ndof == 3
    X = np.linspace(0, 0.25, 37)
    np.testing.assert_array_equal(fb2.evaluate(X, 0.25), fb.evaluate(X, 0.25))
    e = fb.energy_fraction
    assert np.all(np.diff(e) < 0) and 0.999 < e.sum() <= 1 + 1e-12
    # modes are orthogonal in the strain-energy inner product (trapezoid on the file grid)
    rod = preset("prototype").rod
    r = rod.r(fb.X)
    Ks = np.stack([rod.G * np.pi * r**4 / 2, rod.E * np.pi * r**4 / 4, rod.E * np.pi * r**4 / 4,
                   rod.E * np.pi * r**2, rod.G * np.pi * r**2, rod.G * np.pi * r**2])
    G = np.zeros((3, 3))
    for a, b in fb.segments:
        f = np.einsum("iak,ak,jak->ijk", fb.modes[:, :, a:b], Ks[:, a:b], fb.modes[:, :, a:b])
        G += np.trapezoid(f, fb.X[a:b], axis=2)
    off = G - np.diag(np.diag(G))
    assert np.max(np.abs(off)) < 1e-9 * np.max(np.diag(G))


def test_fitted_3dof_statics_within_1pct_of_shooting(fitted_prototype, shooting_reference):
    """3 POD modes: tip within 1 % of L of the independent shooting solution at 1 and 3 N
    (and 7 N, the top of the envelope), where Legendre ky=1,ex=0 is 3-13 % of L off."""
    fb, path = fitted_prototype
    robot = preset("prototype").with_law("linear")    # the shooting solver's law
    L = robot.rod.L
    tips = ramp(GVSModel(robot, fb, Loads(gravity=PROTOTYPE_GRAVITY)), [1.0, 3.0, 7.0])
    plain = ramp(GVSModel(robot, "ky=1,ex=0", Loads(gravity=PROTOTYPE_GRAVITY)), [1.0, 3.0])
    for sol in shooting_reference["solutions"]:
        ref = np.array(sol["tip_m"])
        assert np.linalg.norm(tips[sol["tension_N"]] - ref) < 0.01 * L
        if sol["tension_N"] in plain:
            assert np.linalg.norm(plain[sol["tension_N"]] - ref) > 0.03 * L


def test_cli_basis_fit(tmp_path):
    env_py = [sys.executable, "-m", "tendoscope"]
    out = tmp_path / "b.json"
    p = subprocess.run(env_py + ["basis", "fit", "--robot", "paper-1tendon", "--dof", "2", "--max-tension", "2",
                                 "--out", str(out), "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["dof"] == 2 and out.exists() and d["captured"] > 0.99
    p = subprocess.run(env_py + ["statics", "--robot", "paper-1tendon", "--basis", str(out), "--tension", "1",
                                 "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["q_labels"] == ["pod1", "pod2"]
    p = subprocess.run(env_py + ["basis", "fit", "--robot", "paper-1tendon", "--dof", "0", "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "dof" in p.stderr and "Traceback" not in p.stderr


# --------------------------------------------------------------------------- run-time POD


def test_pod_spec_parse_and_errors():
    from tendoscope.simulation.basis_fit import PodSpec, is_pod_spec, parse_pod_spec

    assert parse_pod_spec("pod:dof=3") == PodSpec(3, 7.0)
    assert parse_pod_spec(" POD: dof=2 , T=3.5") == PodSpec(2, 3.5)
    assert parse_pod_spec("pod:dof=2,T=3.5").spec == "pod:dof=2,T=3.5"
    assert is_pod_spec("pod:dof=1") and not is_pod_spec("ky=2") and not is_pod_spec(None)
    for bad, field in (("pod:", "basis"), ("pod:dof=0", "basis.dof"), ("pod:dof=2,T=-1", "basis.T"),
                       ("pod:dof=2,dof=3", "basis"), ("pod:dof=1_0", "basis.dof"), ("pod:dof=2,x=1", "basis"),
                       ("pod:dof=2,T=nan", "basis.T"), ("pod:dof=13", "basis.dof")):
        with pytest.raises(InputError, match=field):
            parse_pod_spec(bad)
    with pytest.raises(InputError, match="resolve_basis"):   # the model layer cannot fit
        StrainBasis.parse("pod:dof=3")


def test_pod_resolves_once_and_matches_the_converged_statics():
    """``pod:`` is fitted to the robot at run time, once per process; its 2 modes follow the
    converged reference statics of paper-1tendon under 0-2 N with gravity within 1 % of L,
    where the 2-DoF Legendre basis ky=0,ex=0 is several % of L off."""
    from tendoscope.setups.bases import reference_basis
    from tendoscope.simulation.basis_fit import PodSpec, resolve_basis
    from tendoscope.studies.bases import tip_path

    robot = preset("paper-1tendon")
    g = (0.0, 0.0, -9.81)
    fb = resolve_basis("pod:dof=2,T=2", robot, g)
    assert isinstance(fb, FittedBasis) and fb.ndof == 2 and fb.spec == "pod:dof=2,T=2"
    assert resolve_basis(PodSpec(2, 2.0), robot, g) is fb
    assert resolve_basis("ky=2", robot, g) == "ky=2"
    L = robot.rod.L
    ref = tip_path(robot, reference_basis(robot, g), (1.0, 2.0), g)
    pod = tip_path(robot, fb, (1.0, 2.0), g)
    plain = tip_path(robot, "ky=0,ex=0", (1.0, 2.0), g)
    for T in (1.0, 2.0):
        assert np.linalg.norm(pod[T] - ref[T]) < 0.01 * L
        assert np.linalg.norm(plain[T] - ref[T]) > 0.03 * L


def test_cli_pod_basis(tmp_path):
    env_py = [sys.executable, "-m", "tendoscope"]
    p = subprocess.run(env_py + ["statics", "--robot", "paper-1tendon", "--basis", "pod:dof=2,T=2",
                                 "--tension", "1", "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    p = subprocess.run(env_py + ["statics", "--robot", "paper-1tendon", "--basis", "pod:dof=x",
                                 "--tension", "1"], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "basis.dof" in p.stderr
    p = subprocess.run(env_py + ["identify", "example", "--basis", "pod:dof=2"], capture_output=True, text=True)
    assert p.returncode == 2 and "pod:" in p.stderr
