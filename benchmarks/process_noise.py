"""Process-noise discretisation on stiff models (issue 19 item 1): relative error of the
discrete process-noise covariance ``Qd = int_0^h e^{J s} Qc e^{J^T s} ds`` at 100 Hz for the
EKF's Jacobian ``J`` of stiff bases, old (one Van Loan exponential of the whole interval)
against new (:func:`tendoscope.estimation._linalg.discretise`, scaling and squaring of the
Van Loan block). Reference: the Lyapunov equation ``J Qd + Qd J^T = Phi Qc Phi^T - Qc``
(``J`` is invertible without load; scipy's Bartels-Stewart), cross-checked by adaptive
quadrature of the integral (scipy ``quad_vec`` of scipy ``expm``).

Run:  python benchmarks/process_noise.py
"""

from __future__ import annotations

import numpy as np
import scipy.integrate
import scipy.linalg

from tendoscope.estimation._linalg import discretise, expm
from tendoscope.estimation.filtering import GVSSystem, default_noises
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.simulation.basis_fit import resolve_basis

G = (0.0, 0.0, -9.81)
H = 0.01
CASES = [("paper-1tendon", "ky=3,ex=1"), ("paper-1tendon", "compliance:ky=5,ex=1"),
         ("paper-1tendon", "ky=4,ex=4"), ("prototype", "pod:dof=4")]


def old_van_loan(J, Qc, h):
    """The single-exponential Van Loan step the filters used before issue 19."""
    N = J.shape[0]
    Z = np.zeros((2 * N, 2 * N))
    Z[:N, :N] = -h * J
    Z[:N, N:] = h * Qc
    Z[N:, N:] = h * J.T
    with np.errstate(all="ignore"):
        E = expm(Z)
        Phi = E[N:, N:].T
        Qd = Phi @ E[:N, N:]
    return 0.5 * (Qd + Qd.T)


def reference_lyapunov(J, Qc, h):
    Phi = scipy.linalg.expm(h * J)
    Qd = scipy.linalg.solve_continuous_lyapunov(J, Phi @ Qc @ Phi.T - Qc)
    return 0.5 * (Qd + Qd.T)


def reference_quadrature(J, Qc, h):
    lam = np.abs(np.linalg.eigvals(J)).max()
    pts = [h * min(1.0, 2.0**-k * 40.0 / (lam * h)) for k in range(12, -1, -1)]
    edges = np.unique(np.r_[0.0, pts, h])
    out = 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        out = out + scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(J * s) @ Qc @ scipy.linalg.expm(J.T * s),
                                             a, b, epsabs=0.0, epsrel=1e-12)[0]
    return out


def stiff_case(robot_name, basis, x=None):
    """``(J, Qc)`` of the EKF at rest (or at ``x``) for a basis of a preset robot."""
    robot = preset(robot_name)
    m = GVSModel(robot, resolve_basis(basis, robot, G), Loads(G))
    sysm = GVSSystem(m)
    Qc, _ = default_noises(sysm)
    x = np.zeros(sysm.nx) if x is None else x
    return sysm.jacobian(x, np.zeros(m.n_a)), Qc


def main():
    print(f"{'robot':14s} {'basis':22s} {'h|lambda|':>9s} {'old rel. err':>12s} {'new rel. err':>12s} "
          f"{'quad vs lyap':>12s}")
    for robot_name, basis in CASES:
        J, Qc = stiff_case(robot_name, basis)
        hl = H * np.abs(np.linalg.eigvals(J)).max()
        ref = reference_lyapunov(J, Qc, H)
        quad = reference_quadrature(J, Qc, H)
        nrm = np.linalg.norm(ref)
        old = old_van_loan(J, Qc, H)
        new = discretise(J, Qc, np.zeros((J.shape[0], 1)), H)[1]
        e_old = np.linalg.norm(old - ref) / nrm
        print(f"{robot_name:14s} {basis:22s} {hl:9.0f} {e_old:12.1e} {np.linalg.norm(new - ref) / nrm:12.1e} "
              f"{np.linalg.norm(quad - ref) / nrm:12.1e}")


if __name__ == "__main__":
    main()
