"""Issue 19: the Kalman filters stay right on stiff models.

- the discrete process noise ``Qd`` against independent computations (a closed form, scipy's
  Lyapunov solver, adaptive quadrature) at ``h |lambda|`` up to 828, where one Van Loan
  exponential of the whole interval gave NaN;
- NEES / NIS of the EKF and UKF on the filter's own stochastic system (stiff basis, unknown
  1 N tip load, sine input; a short seeded version of ``benchmarks/nees.py``, whose truth
  ``stochastic_run`` is checked against the stiff Radau integrator by ``check_truth``);
- a diverging filter reports its own status, naming the filter and the time."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from tendoscope.estimation._linalg import discretise
from tendoscope.estimation.ekf import EKF
from tendoscope.estimation.filtering import GVSSystem, default_noises
from tendoscope.estimation.ukf import UKF
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset

G = (0.0, 0.0, -9.81)
H = 0.01


def _bench(name):
    spec = importlib.util.spec_from_file_location(name, Path(__file__).parents[1] / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("lam", [1.0, 65.0 / H, 828.0 / H])
def test_discretisation_of_a_damped_oscillator_matches_the_closed_form(lam):
    """Critically damped 2x2 oscillator ``x'' + 2 w x' + w^2 x = noise`` (Qc on the rate):
    Phi and Qd have closed forms (integrals of t^k e^{-2 w t}); G0, G1 by quadrature."""
    w = lam
    J = np.array([[0.0, 1.0], [-w * w, -2 * w]])
    Qc = np.diag([0.0, 1.0])
    Phi, Qd, G0, G1 = discretise(J, Qc, np.eye(2), H)
    e = np.exp(-w * H)
    # (entries of e^{-65} and e^{-828} need only be right relative to the identity's scale)
    np.testing.assert_allclose(Phi, e * np.array([[1 + w * H, H], [-w * w * H, 1 - w * H]]), rtol=1e-8,
                               atol=1e-15)

    def moments(k):  # int_0^H s^k e^{-2 w s} ds, k = 0, 1, 2, in closed form
        a = 2 * w
        ea = np.exp(-a * H)
        return [(1 - ea) / a, (1 - ea * (1 + a * H)) / a**2,
                (2 - ea * (2 + 2 * a * H + (a * H) ** 2)) / a**3][k]

    # e^{J s} e2 = e^{-w s} [s, 1 - w s]
    m0, m1, m2 = moments(0), moments(1), moments(2)
    ref = np.array([[m2, m1 - w * m2], [m1 - w * m2, m0 - 2 * w * m1 + w * w * m2]])
    np.testing.assert_allclose(Qd, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    for Gk, wgt in ((G0, lambda s: 1.0), (G1, lambda s: s / H)):
        q = scipy.integrate.quad_vec(lambda s, wgt=wgt: scipy.linalg.expm(J * (H - s)) * wgt(s), 0.0, H,
                                     epsabs=0.0, epsrel=1e-12, points=[H * (1 - min(1.0, 30 / (w * H)))])[0]
        np.testing.assert_allclose(Gk, q, rtol=1e-8, atol=1e-10 * np.abs(q).max())


@pytest.mark.parametrize("basis, hl", [("ky=3,ex=1", 65), ("compliance:ky=5,ex=1", 557), ("ky=4,ex=4", 828)])
def test_process_noise_of_stiff_bases_matches_lyapunov(basis, hl):
    """The EKF's Qd at 100 Hz for the stiff bases of the issue (paper rod, at rest) against
    scipy's Lyapunov solve of ``J Qd + Qd J^T = Phi Qc Phi^T - Qc`` (Phi from scipy)."""
    m = GVSModel(preset("paper-1tendon"), basis, Loads(G))
    sysm = GVSSystem(m)
    Qc, _ = default_noises(sysm)
    J = sysm.jacobian(np.zeros(sysm.nx), np.zeros(1))
    assert H * np.abs(np.linalg.eigvals(J)).max() == pytest.approx(hl, rel=0.01)
    Phi, Qd, _, _ = discretise(J, Qc, np.zeros((sysm.nx, 1)), H)
    Phi_ref = scipy.linalg.expm(H * J)
    ref = scipy.linalg.solve_continuous_lyapunov(J, Phi_ref @ Qc @ Phi_ref.T - Qc)
    assert np.linalg.norm(Phi - Phi_ref) <= 1e-8 * np.linalg.norm(Phi_ref)
    assert np.linalg.norm(Qd - ref) <= 1e-8 * np.linalg.norm(ref)
    assert np.linalg.eigvalsh(Qd).min() > -1e-12 * np.abs(Qd).max()


@pytest.fixture(scope="module")
def stiff_run():
    # the filter's own stochastic system (benchmarks/nees.py: since issue 19 the truth carries the
    # process noise the filter assumes, follows the sampled input linearly between samples and
    # the filter starts from a draw of N(x_0, P0); the noise-free truth made every filter look
    # conservative: zero error along the stiff modes, where P = SIG_X^2 / 2 lambda)
    # (the benchmark's 20 truth substeps: with 10 the truth's own local-linearisation error
    # along the stiff modes took the EKF's NEES to 16.8 of a bound of 16.9)
    return _bench("nees").stochastic_run("paper-1tendon", "ky=3,ex=1", 4.0)


@pytest.mark.parametrize("cls", [EKF, UKF])
def test_nees_and_nis_on_a_stiff_basis_under_an_unknown_tip_load(stiff_run, cls):
    """ky=3,ex=1 (h |lambda| = 65), unknown 1 N tip load estimated, 3 N 3 rad/s sine, 4 s:
    mean NEES within +-30 % of nx and NIS of 1 (measured 14.5 / 14.7 for 13 states with
    the exact Jacobian, NIS 0.95; before issue 19: NaN covariance, then 9.8 / 8.4 against
    the noise-free truth).
    On ky=4,ex=4 the EKF is at the edge (27 for 21 with the exact Jacobian, 30 before) and
    both filters are far off on compliance:ky=5,ex=1 (docs/estimators.md)."""
    model, t, y, u_a, truth, x0 = stiff_run
    nees, nis, nx = _bench("nees").nees_nis(cls, model, t, y, u_a, truth, x0=x0)
    assert 0.7 * nx < nees < 1.3 * nx, (cls.name, nees, nx)
    assert 0.7 < nis < 1.3, (cls.name, nis)


@pytest.mark.parametrize("cls", [EKF, UKF])
def test_a_diverging_filter_reports_its_own_status(cls):
    """A state beyond limits.MAX_STATE (here: a huge initial rate) is the filter's 'diverged'
    status with a message naming the filter and the time, never an InputError about q."""
    m = GVSModel(preset("paper-1tendon"), "ky=1", Loads(G))
    f = cls(m)
    f.update(0.0, [0.0], [0.0])
    f.x[1] = 1e7
    with pytest.warns(RuntimeWarning, match=f"{cls.name} diverged at t = 0.0100 s"):
        e = f.update(0.01, [0.0], [0.0])
    assert e.status == "diverged" and "MAX_STATE" in e.message

