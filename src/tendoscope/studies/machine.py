"""The machine a benchmark runs on, for :mod:`tendoscope.studies.bench`: CPU, load, library
versions, BLAS and thread settings (:func:`machine_info`), and the first-call (JIT compile or
cache load) time of a fresh process (:func:`bench_jit`). Split from the benchmark definitions
by topic: nothing here measures tendoscope's physics."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile

_JIT_SCRIPT = """\
import time; t = time.perf_counter()
import json
import numpy as np
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.setups.paper import PAPER_LAW
t1 = time.perf_counter()
m = GVSModel(preset("paper-3tendon").with_law(PAPER_LAW), "ky=4,ex=4", Loads(gravity=(0, 0, -9.81)))
m.evaluate(np.full(m.n, 0.1), np.full(m.n, 0.1))
t2 = time.perf_counter()
print("BENCH-JIT " + json.dumps({"first_call_s": t2 - t, "import_s": t1 - t,
                                 "build_and_evaluate_s": t2 - t1}))
"""

# ----------------------------------------------------------------------- machine


def _openblas_info() -> dict:
    """OpenBLAS core and thread count of numpy's bundled OpenBLAS (best effort)."""
    import ctypes
    import glob

    import numpy as np

    out: dict = {}
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        out["blas"] = f"{blas.get('name')} {blas.get('version')}"
    except Exception:  # noqa: BLE001 -- purely informative
        out["blas"] = None
    libdir = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in glob.glob(os.path.join(libdir, "*openblas*")):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for suffix in ("64_", ""):
            for prefix in ("scipy_openblas_", "openblas_"):
                try:
                    core = getattr(lib, f"{prefix}get_corename{suffix}")
                    nth = getattr(lib, f"{prefix}get_num_threads{suffix}")
                except AttributeError:
                    continue
                core.restype = ctypes.c_char_p
                nth.restype = ctypes.c_int
                out["openblas_core"] = core().decode()
                out["openblas_threads"] = int(nth())
                return out
    return out


def machine_info() -> dict:
    """CPU count, load, versions, BLAS and the thread/core environment variables."""
    import numba
    import numpy as np
    import scipy

    model = None
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), None)
    except OSError:
        model = platform.processor() or None
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = None
    try:
        load = list(os.getloadavg())
    except OSError:
        load = None
    core = os.environ.get("OPENBLAS_CORETYPE")
    info = {
        "cpu_count": os.cpu_count(),
        "cpu_affinity": affinity,
        "cpu_model": model,
        "load_average": load,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "openblas_coretype_set": core is not None,
        "openblas_coretype": core,
        "thread_env": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                       "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")},
        "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR"),
    }
    info.update(_openblas_info())
    return info


# ----------------------------------------------------------------------- JIT


def _jit_subprocess(cache_dir: str | None = None) -> dict:
    pkg_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ)
    env["PYTHONPATH"] = pkg_parent + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["NUMBA_DEBUG_CACHE"] = "1"
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    p = subprocess.run([sys.executable, "-c", _JIT_SCRIPT], env=env, capture_output=True,
                       text=True, timeout=900)
    lines = p.stdout.splitlines()
    res = next((json.loads(ln[10:]) for ln in lines if ln.startswith("BENCH-JIT ")), None)
    if p.returncode != 0 or res is None:
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"first_call_s": None, "error": f"exit {p.returncode}: {tail[0]}"}
    res["kernels_loaded"] = sum("[cache] data loaded" in ln for ln in lines)
    res["kernels_compiled"] = sum("[cache] data saved" in ln for ln in lines)
    return res


def bench_jit(cold: bool = True) -> dict:
    """First-call time of a fresh process with the cache as it is, again (now warm), and,
    with ``cold``, with an empty temporary cache directory (compile)."""
    first = _jit_subprocess()
    again = _jit_subprocess()
    out = {"first_call_s": first.get("first_call_s"),
           "cache_warm": (first.get("kernels_compiled") == 0 and first.get("kernels_loaded", 0) > 0),
           "as_is": first, "second_process": again, "compile_s": None, "cold": None}
    if cold:
        with tempfile.TemporaryDirectory(prefix="tendoscope-bench-numba-") as d:
            c = _jit_subprocess(d)
        out["cold"] = c
        out["compile_s"] = c.get("first_call_s")
    return out
