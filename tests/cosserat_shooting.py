"""An independent solver of linear-law Cosserat-rod statics with disk-guided tendons.

Test reference only: it shares nothing with tendoscope's GVS code (no basis, no Magnus
expansion, no kernels) -- it integrates the classical strong form with scipy's ``solve_ivp``
and closes the boundary-value problem by shooting (Newton's method on the unknowns below).

Rod (spatial frame, base clamped at the origin along +x, ``R(0) = I``)::

    r' = R nu,   R' = R hat(kappa),   n' = -rho A(X) g,   m' = -r' x n
    [kappa; nu] = [0; e_x] + diag(G 2I, E I, E I, E A, G A, G A)^-1 [R^T m; R^T n]

``n, m`` are the force and moment the distal part exerts on the proximal part; a point
force ``F`` at ``X_i`` applied at ``p_i`` makes ``n(X_i-) = n(X_i+) + F`` and
``m(X_i-) = m(X_i+) + (p_i - r_i) x F``; the free tip has ``n(L+) = m(L+) = 0``.

Disk-guided tendon (paper eqs. 23-26, written again from the paper): holes
``p_0 = d_0`` (base plate), ``p_i = r(X_i) + R(X_i) d_i``; chord unit vectors
``e_j = (p_(j+1) - p_j) / |...|``; chord tensions ``T_j = T exp(-mu sum_(m<=j) phi_m)`` with
``phi_m`` the angle between ``e_(m-1)`` and ``e_m``; force on the rod at disk ``i``
``f_i = -T_(i-1) e_(i-1) + T_i e_i`` (anchor: ``-T_(nd-1) e_(nd-1)``).

Unknowns: the base wrench ``n(0), m(0)`` and the hole positions ``p_1..p_nd``; residuals:
the tip wrench and the mismatch between the guessed and the integrated hole positions.
With ``shear=False`` the rod is shear-rigid (``nu_y = nu_z = 0``), like a GVS basis
without ``sy, sz`` modes.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


class DiskRodShooting:
    """Statics of ``robot`` (a tendoscope Robot: only its rod numbers and disk geometry are
    read) under tensions of its disk tendons and gravity ``g`` [m/s^2]."""

    def __init__(self, robot, gravity=(0.0, 0.0, 0.0), shear=True, rtol=1e-10):
        rod = robot.rod
        self.L, self.E, self.G, self.rho = rod.L, rod.E, rod.E / (2 * (1 + rod.nu)), rod.rho
        self.r_of = rod.r
        self.g = np.asarray(gravity, float)
        self.shear = shear
        self.rtol = rtol
        self.tendons = []
        for t in robot.tendons:
            X = np.array(t.X, float)
            d = np.array([[0.0, y, z] for y, z in t.offsets])
            d0 = np.array([0.0, t.base_offset[0], t.base_offset[1]])
            self.tendons.append((X, d, d0, float(t.mu)))
        self.cuts = np.unique(np.concatenate([[0.0, self.L]] + [t[0] for t in self.tendons]))
        self.x = None

    # strong form
    def _rhs(self, X, s):
        R = s[3:12].reshape(3, 3)
        n, m = s[12:15], s[15:18]
        r = float(self.r_of(X))
        A, I = np.pi * r**2, np.pi * r**4 / 4
        ml, nl = R.T @ m, R.T @ n
        k0, k1, k2 = ml[0] / (self.G * 2 * I), ml[1] / (self.E * I), ml[2] / (self.E * I)
        nu = np.array([1.0 + nl[0] / (self.E * A),
                       nl[1] / (self.G * A) if self.shear else 0.0,
                       nl[2] / (self.G * A) if self.shear else 0.0])
        dr = R @ nu
        Kh = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
        out = np.empty(18)
        out[:3] = dr
        out[3:12] = (R @ Kh).ravel()
        out[12:15] = -self.rho * A * self.g
        out[15] = -(dr[1] * n[2] - dr[2] * n[1])
        out[16] = -(dr[2] * n[0] - dr[0] * n[2])
        out[17] = -(dr[0] * n[1] - dr[1] * n[0])
        return out

    def _forces(self, holes, tensions):
        """Forces (spatial) on the rod at each disk of each tendon."""
        out = []
        for (_X, _d, d0, mu), P, T in zip(self.tendons, holes, tensions, strict=True):
            pts = np.vstack([d0, P])
            ch = np.diff(pts, axis=0)
            e = ch / np.linalg.norm(ch, axis=1)[:, None]
            phi = np.arctan2(np.linalg.norm(np.cross(e[:-1], e[1:]), axis=1), np.sum(e[:-1] * e[1:], axis=1))
            Tj = T * np.exp(-mu * np.concatenate([[0.0], np.cumsum(phi)]))
            f = -Tj[:, None] * e
            f[:-1] += Tj[1:, None] * e[1:]
            out.append(f)
        return out

    def integrate(self, x, tensions, dense=False):
        """Integrate from the base with unknowns ``x``; returns (tip wrench, hole mismatch,
        states at the cuts, optional dense solution list)."""
        nd = [len(t[0]) for t in self.tendons]
        holes, k = [], 6
        for n_ in nd:
            holes.append(x[k:k + 3 * n_].reshape(n_, 3))
            k += 3 * n_
        forces = self._forces(holes, tensions)
        s = np.concatenate([np.zeros(3), np.eye(3).ravel(), x[:3], x[3:6]])
        mism = [np.zeros((n_, 3)) for n_ in nd]
        sols = []
        for a, b in zip(self.cuts[:-1], self.cuts[1:], strict=True):
            sol = solve_ivp(self._rhs, (a, b), s, method="DOP853", rtol=self.rtol, atol=1e-14,
                            dense_output=dense)
            if dense:
                sols.append(sol)
            s = sol.y[:, -1].copy()
            R, r = s[3:12].reshape(3, 3), s[:3]
            for j, (X, d, _d0, _mu) in enumerate(self.tendons):
                for i in np.nonzero(np.isclose(X, b, rtol=0, atol=1e-12))[0]:
                    p = r + R @ d[i]
                    mism[j][i] = p - holes[j][i]
                    F = forces[j][i]
                    s[12:15] -= F                       # n(X+) = n(X-) - F
                    s[15:18] -= np.cross(p - r, F)
        res = np.concatenate([s[12:18]] + [mm.ravel() for mm in mism])
        return res, s, sols

    def _root(self, T, x0, tol=1e-9, max_iter=12):
        """Newton's method with a forward-difference Jacobian and step halving; ``None``
        when it does not converge (the caller takes a smaller load step)."""
        x = x0.copy()
        f = self.integrate(x, T)[0]
        for _ in range(max_iter):
            if np.max(np.abs(f)) <= tol:
                return x
            J = np.empty((f.size, x.size))
            for k in range(x.size):
                h = 1e-6 * max(1.0, abs(x[k]))
                xp = x.copy()
                xp[k] += h
                J[:, k] = (self.integrate(xp, T)[0] - f) / h
            dx = np.linalg.lstsq(J, -f, rcond=None)[0]
            for _ in range(6):
                fn = self.integrate(x + dx, T)[0]
                if np.linalg.norm(fn) < np.linalg.norm(f):
                    break
                dx *= 0.5
            else:
                return None
            x, f = x + dx, fn
        return x if np.max(np.abs(f)) <= tol else None

    def solve(self, tensions, steps=1):
        """Equilibrium under ``tensions`` [N] (one per tendon, >= 0), by ``steps`` load steps
        (halved on failure) from the last solution (or the straight rod). Returns the tip
        position [m]."""
        tensions = np.asarray(tensions, float)
        if self.x is None:
            x = [np.zeros(6)]
            for X, d, _d0, _mu in self.tendons:
                x.append((np.column_stack([X, np.zeros_like(X), np.zeros_like(X)]) + d).ravel())
            self.x = np.concatenate(x)
            self.t_last = np.zeros_like(tensions)
            self.t_cur, self._prev = self.t_last, None
        t0 = self.t_last
        lam, dlam = 0.0, 1.0 / steps
        while lam < 1.0 - 1e-12:
            nxt = min(1.0, lam + dlam)
            T = t0 + nxt * (tensions - t0)
            guess = self.x
            if self._prev is not None:          # secant predictor along the load path
                (Tp, xp) = self._prev
                dT, dTp = np.linalg.norm(T - self.t_cur), np.linalg.norm(self.t_cur - Tp)
                if dTp > 0:
                    guess = self.x + (self.x - xp) * dT / dTp
            x = self._root(T, guess)
            if x is None and guess is not self.x:
                x = self._root(T, self.x)
            if x is None:
                dlam /= 2
                if dlam < 1e-3:
                    raise RuntimeError(f"shooting did not converge on the way to T = {tensions}")
                continue
            self._prev = (self.t_cur, self.x)
            self.x, self.t_cur, lam = x, T, nxt
        self.t_last = tensions
        return self.integrate(self.x, tensions)[1][:3]

    def centreline(self, X):
        """Centre-line positions (len(X), 3) [m] at arc lengths ``X`` of the last solution."""
        _, _, sols = self.integrate(self.x, self.t_last, dense=True)
        out = np.empty((len(X), 3))
        for k, x in enumerate(X):
            j = min(np.searchsorted(self.cuts, x, side="right") - 1, len(sols) - 1)
            out[k] = sols[j].sol(x)[:3]
        return out


REFERENCE_FILE = "data/disk_shooting_prototype.json"
"""Shipped shooting solutions (tests/data), written by running this module."""

REFERENCE_TENSIONS = (1.0, 3.0, 7.0)
REFERENCE_STATIONS = 11


def write_reference(path=None):
    """Solve the prototype (10 disks, mu = 0.1, gravity, shear-rigid) at
    :data:`REFERENCE_TENSIONS` by continuation in 0.5 N steps and write the tip and
    :data:`REFERENCE_STATIONS` centre-line points per tension as JSON."""
    import json
    import pathlib

    from tendoscope.setups import preset
    from tendoscope.setups.prototype import PROTOTYPE_GRAVITY

    robot = preset("prototype")
    sh = DiskRodShooting(robot, PROTOTYPE_GRAVITY, shear=False, rtol=1e-10)
    Xs = np.linspace(0.0, robot.rod.L, REFERENCE_STATIONS)
    out = {"robot": "prototype", "gravity": list(PROTOTYPE_GRAVITY), "shear": False, "law": "linear",
           "stations_m": Xs.tolist(), "solutions": []}
    T = 0.0
    for target in REFERENCE_TENSIONS:
        while T < target - 1e-12:
            T = min(target, T + 0.5)
            sh.solve([T], steps=1)
        out["solutions"].append({"tension_N": target, "tip_m": sh.solve([target]).tolist(),
                                 "centreline_m": sh.centreline(Xs).tolist()})
    path = pathlib.Path(path or pathlib.Path(__file__).parent / REFERENCE_FILE)
    path.write_text(json.dumps(out, indent=1) + "\n")
    return path


if __name__ == "__main__":
    print(write_reference())
