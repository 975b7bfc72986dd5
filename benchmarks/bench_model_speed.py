"""Issue 19 (speed): run-time POD fits, ``basis fit`` and the model evaluation, one table.

    python benchmarks/bench_model_speed.py [--repeat 3] [--no-fit] [--no-eval]

Prints, for the prototype (``pod:dof=3`` under its gravity) and paper-3tendon
(``pod:dof=4`` under ``(0, 0, -9.81)``): the wall time of the run-time POD fit
(:func:`tendoscope.simulation.basis_fit.resolve_basis`) on its first call in a fresh process
(numba kernels loaded from the on-disk cache, nothing compiled if it is warm) and the minimum
over ``--repeat`` further calls with the fit cache cleared (numba warm); and
``tendoscope basis fit --robot prototype --dof 3`` (:func:`fit_pod_basis`, the converged
reference, 15 levels), minimum over repeats. Then ``GVSModel.evaluate`` at 1 and 10 DoF as
``tendoscope bench`` measures it (:func:`tendoscope.studies.bench.bench_model_eval`: min over
blocks of the median of the calls), one and three tendons.

All times are wall clock; on a shared machine compare only runs made back to back, and
note ``uptime``. OpenBLAS threads on a busy machine can make the 110-DoF Newton solves of
``basis fit`` 100x slower (``OPENBLAS_NUM_THREADS=1`` avoids it; the line says which).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

FIRST_CALL = """
import time
t0 = time.perf_counter()
from tendoscope.setups import preset
from tendoscope.simulation.basis_fit import resolve_basis
r = preset({robot!r})
t1 = time.perf_counter()
resolve_basis({spec!r}, r, {gravity!r})
print(time.perf_counter() - t1, t1 - t0)
"""

CASES = (("prototype", "pod:dof=3", None), ("paper-3tendon", "pod:dof=4", (0.0, 0.0, -9.81)))


def _gravity(robot, g):
    if g is not None:
        return g
    from tendoscope.setups.prototype import PROTOTYPE_GRAVITY

    return PROTOTYPE_GRAVITY


def first_call(robot: str, spec: str, g) -> tuple[float, float]:
    """``(fit seconds, import seconds)`` of the first ``resolve_basis`` in a fresh process."""
    code = FIRST_CALL.format(robot=robot, spec=spec, gravity=tuple(_gravity(robot, g)))
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    fit, imp = (float(x) for x in out.stdout.split())
    return fit, imp


def warm(fun, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fun()
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-fit", action="store_true")
    ap.add_argument("--no-eval", action="store_true")
    a = ap.parse_args(argv)
    print(f"nproc {os.cpu_count()}, load {os.getloadavg()[0]:.1f}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    if not a.no_fit:
        from tendoscope.setups import preset
        from tendoscope.simulation import basis_fit as bf

        for robot, spec, g in CASES:
            fit1, imp = first_call(robot, spec, g)
            r, grav = preset(robot), _gravity(robot, g)

            def run(r=r, spec=spec, grav=grav):
                bf._POD_CACHE.clear()
                bf.resolve_basis(spec, r, grav)

            run()
            print(f"{robot:14s} {spec:10s} run-time POD fit: first call {fit1:6.2f} s (after "
                  f"{imp:.1f} s of imports), numba-warm {warm(run, a.repeat):6.2f} s")
        r, grav = preset("prototype"), _gravity("prototype", None)
        t = warm(lambda: bf.fit_pod_basis(r, 3, 7.0, grav), max(1, a.repeat - 1))
        print(f"{'prototype':14s} basis fit --dof 3 (converged reference, 15 levels): {t:6.2f} s")
    if not a.no_eval:
        from tendoscope.studies.bench import bench_model_eval

        for robot in ("paper-1tendon", "paper-3tendon"):
            ev = bench_model_eval(robot)["evaluate"]
            print(f"{robot:14s} evaluate: 1 DoF {ev['1']:5.1f} us, 10 DoF {ev['10']:5.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
