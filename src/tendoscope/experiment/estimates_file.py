"""The estimates file of ``tendoscope estimate --out`` / ``live --output``.

:func:`write_estimates` writes the per-sample estimates of an
:class:`~tendoscope.experiment.evaluation.EstimationReport` as CSV (atomically, every
number as ``repr``, a chunk of rows at a time), :func:`read_estimates` reads such a file
back. Re-exported by
:mod:`tendoscope.experiment.evaluation`.

What a redraw needs (issue 19): the header records the model's ``gravity`` [m/s^2], the
``robot_sha256`` (SHA-256 of :func:`tendoscope.model.robotfile.dump_robot` of the resolved
robot, so a preset and its dumped file agree) and the ``basis_fit`` settings of a fitted
basis (``none`` for a spec basis); :func:`redraw_lines` writes them and
:func:`check_redraw` (``tendoscope view``) refuses a model that differs from them with one
line naming the field, the recorded value and the given one. A file written before these
lines existed still loads, with one :class:`EstimatesWarning`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tendoscope.errors import InputError
from tendoscope.fileio import atomic_write

if TYPE_CHECKING:
    from tendoscope.experiment.report import EstimationReport

REDRAW_KEYS = ("gravity", "robot_sha256", "basis_fit")
"""The header keys :func:`check_redraw` compares (``# key: value`` lines)."""


class EstimatesWarning(UserWarning):
    """An estimates file lacks what a redraw needs (written by an older tendoscope)."""


def robot_digest(robot) -> str:
    """SHA-256 (hex) of the robot file text of ``robot``
    (:func:`tendoscope.model.robotfile.dump_robot`), or ``"unrecorded"`` for a robot a file
    cannot hold (Python radius or routing functions)."""
    import hashlib

    from tendoscope.model.robotfile import dump_robot

    try:
        text = dump_robot(robot)
    except InputError:
        return "unrecorded"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def basis_fit_text(basis) -> str:
    """The fit settings of a fitted basis as one line (``key=value`` pairs of its
    ``source`` without the snapshot energies), ``none`` for a spec basis."""
    src = getattr(basis, "source", None)
    if not src:
        return "none" if src is None else "unrecorded"
    parts = []
    for k in sorted(src):
        if k in ("energy_fraction_all", "inner_product", "spec"):
            continue
        v = src[k]
        if isinstance(v, list | tuple):
            v = "[" + " ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v) + "]"
        elif isinstance(v, float):
            v = f"{v:g}"
        parts.append(f"{k}={v}")
    gps = getattr(basis, "gauss_per_section", None)
    if gps is not None:
        parts.append(f"gauss_per_section={gps}")
    return "; ".join(parts)


def gravity_text(g) -> str:
    """``gx, gy, gz`` [m/s^2] at full precision."""
    return ", ".join(repr(float(x)) for x in g)


def redraw_lines(model) -> list[str]:
    """The ``# gravity``, ``# robot_sha256`` and ``# basis_fit`` header lines of ``model``."""
    return [f"# gravity: {gravity_text(model.loads.gravity)}",
            f"# robot_sha256: {robot_digest(model.robot)}",
            f"# basis_fit: {basis_fit_text(model.basis)}"]


def recorded_gravity(meta) -> tuple[float, float, float] | None:
    """The ``# gravity`` of an estimates file's metadata [m/s^2], ``None`` if absent."""
    from tendoscope.parsing import parse_float

    if "gravity" not in meta:
        return None
    try:
        g = tuple(parse_float(x.strip()) for x in meta["gravity"].split(","))
    except ValueError:
        g = ()
    if len(g) != 3:
        raise InputError("gravity", meta["gravity"], "gx, gy, gz [m/s^2] in the estimates file's header")
    return g


def check_redraw(meta, model, path="") -> None:
    """Refuse (:class:`InputError`, one line: field, given value, recorded value) a
    ``model`` that differs from what the estimates file ``meta`` records (gravity, robot
    digest, basis spec and fit settings); warn once (:class:`EstimatesWarning`) for a file that
    records none or only some of them."""
    import warnings

    missing = [k for k in REDRAW_KEYS if k not in meta]
    if missing:
        warnings.warn(f"{path or 'the estimates file'} does not record {', '.join(missing)} (written by an "
                      "older tendoscope): the view cannot check that it redraws the model of the run",
                      EstimatesWarning, stacklevel=2)
    g = recorded_gravity(meta)
    if g is not None and not np.allclose(g, model.loads.gravity, rtol=1e-12, atol=1e-12):
        raise InputError("gravity", gravity_text(model.loads.gravity),
                         f"the estimates file's {gravity_text(g)} [m/s^2] (leave out --gravity to use it)")
    was = meta.get("basis", "").split(" (")[0].strip()
    if was and was != model.basis.spec:
        raise InputError("basis", model.basis.spec, f"the estimates file's {was} (leave out --basis to use it)")
    given = redraw_lines(model)
    for key, line in zip(REDRAW_KEYS[1:], given[1:], strict=True):
        if key not in meta:
            continue
        now = line.split(": ", 1)[1].strip()
        was = meta[key].strip()
        if was != now:
            what = "robot" if key == "robot_sha256" else "basis fit"
            raise InputError(key, now, f"the estimates file's {was} (the {what} of the run; "
                             f"give the run's {'robot' if key == 'robot_sha256' else 'basis'})")


def estimates_header(report: EstimationReport) -> list[str]:
    """The ``#`` comment lines and the header line of the estimates file of ``report``."""
    n = report.model.n
    s = report.summary()
    lines = ["# tendoscope estimates v1",
             f"# robot: {s['robot']}",
             f"# basis: {s['basis']} ({n} DoF)",
             f"# estimator: {s['estimator']}"] + redraw_lines(report.model)
    o = s["observer"]
    if "Q" in o:
        lines.append(f"# observer: Q={o['Q']}, R={o['R']}, alpha={o['alpha']}, substeps={o['substeps']}")
    else:
        given = ", ".join(f"{k}={o[k]}" for k in ("process_noise", "measurement_noise") if k in o)
        lines.append("# filter: " + (given or "default noises"))
    load_cols = load_columns(report.load_labels) if report.load_labels is not None else []
    if load_cols:
        lines.append("# load status: " + ", ".join(f"{c}={st}" for c, st in zip(load_cols, report.load_status,
                                                                                 strict=True)))
    for k in ("samples", "skipped_samples", "mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m",
              "convergence_time_s", "real_time_ratio"):
        v = s[k]
        lines.append(f"# {k}: {'' if v is None else (f'{v:.6g}' if isinstance(v, float) else v)}")
    head = ["t", "status"] + [f"q{j + 1}" for j in range(n)] + [f"qd{j + 1}" for j in range(n)] + \
        ["tip_x", "tip_y", "tip_z"] + load_cols
    lines.append(",".join(head))
    return lines


def format_rows(t, status, q, qdot, tip, load=None) -> str:
    """CSV rows ``t, status, q.., qd.., tip.., load..`` (every number as ``repr``) of a block
    of estimates (``t`` (B,), ``status`` B names, the others (B, m))."""
    cols = [q, qdot, tip] + ([load] if load is not None else [])
    block = np.hstack(cols).tolist()
    ts = np.asarray(t, dtype=float).tolist()
    return "".join(f"{ts[i]!r},{status[i]}," + ",".join(map(repr, block[i])) + "\n" for i in range(len(ts)))


class EstimatesSpool:
    """The rows of an estimates file written while the run goes (the header, which holds the
    summary figures, is known only at its end): an anonymous temporary file in ``directory``
    (default the system's temporary directory; give the output's own, so no other file
    system fills up), gone when closed. :func:`write_estimates` copies it after the header."""

    def __init__(self, directory=None):
        import tempfile

        self._fh = tempfile.TemporaryFile("w+", encoding="utf-8", newline="\n", dir=directory)
        self.rows = 0

    def write(self, t, status, q, qdot, tip, load=None) -> None:
        """Append a block of rows (:func:`format_rows`)."""
        self._fh.write(format_rows(t, status, q, qdot, tip, load))
        self.rows += len(t)

    def copy_to(self, out) -> None:
        """Copy every row written so far to the open text file ``out``."""
        import shutil

        self._fh.flush()
        self._fh.seek(0)
        shutil.copyfileobj(self._fh, out, 1 << 20)
        self._fh.seek(0, 2)

    def close(self) -> None:
        self._fh.close()


def write_estimates(path, report: EstimationReport, decimals: int | None = None) -> None:
    """Write the per-sample estimates as CSV, atomically (temp file + ``os.replace``),
    every number as ``repr`` (it reads back as the same float64), a chunk of rows at a
    time (``decimals`` is accepted for compatibility and ignored). The rows come from the
    report's kept arrays, or from its :class:`EstimatesSpool` (``estimate_recording(...,
    keep=False, spool=True)``).

    Columns: ``t`` [s], ``status``, ``q1..qn``, ``qd1..qdn`` (units of
    :mod:`tendoscope.model.basis`: rad or -, per second for ``qd``), ``tip_x, tip_y, tip_z`` [m]
    (base frame); with load estimation ``load_x, load_y, load_z`` [N] (spatial frame; the
    force at the first load point; further points ``load2_x``, ...; moments ``moment_x``,
    ... [N*m]). ``#`` comment lines before the header give the robot, the basis, the
    estimator and its options, the load components' status and the summary metrics.
    """
    lines = estimates_header(report)
    spool = getattr(report, "spool", None)
    if report.q is None and spool is None:
        raise InputError("report", "no per-sample estimates",
                         "a report with its estimates kept (keep=True) or spooled (spool=True)")

    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write("\n".join(lines) + "\n")
            if report.q is None:
                spool.copy_to(fh)
                return
            n, K = report.model.n, report.samples
            has_qd = report.qdot.shape[0] == K
            for a in range(0, K, WRITE_CHUNK_ROWS):   # a chunk of rows at a time
                b = min(a + WRITE_CHUNK_ROWS, K)
                fh.write(format_rows(report.t[a:b], report.status[a:b], report.q[a:b],
                                     report.qdot[a:b] if has_qd else np.full((b - a, n), np.nan),
                                     report.tip[a:b], report.load[a:b] if report.load is not None else None))

    atomic_write(path, write)


WRITE_CHUNK_ROWS = 1000
"""Rows formatted at a time by :func:`write_estimates` (bounded memory for long runs)."""


def load_columns(labels) -> list[str]:
    """Estimates-file column names of the load components ``labels`` (``"Fx@0.25m"``, ...;
    load-cell offsets ``"offset<i>"`` [N] keep their label)."""
    points: list[str] = []
    out = []
    for lab in labels:
        if "@" not in lab:   # a load-cell offset, "offset<i>" [N] (tendoscope.estimation.offset)
            out.append(lab)
            continue
        kind, axis, at = lab[0], lab[1], lab.split("@", 1)[1]
        if at not in points:
            points.append(at)
        p = points.index(at)
        out.append(f"{'load' if kind == 'F' else 'moment'}{'' if p == 0 else p + 1}_{axis}")
    return out


def read_estimates(path):
    """Read an estimates CSV (:func:`write_estimates`, or ``tendoscope live --output
    FILE.csv``): ``(metadata, t (K,) [s], q (K, n), qdot (K, n), status (K,))``, with
    ``metadata`` the ``# key: value`` comments (``basis`` is the spec, without the DoF
    note). :class:`InputError` naming the line and column for a bad file."""
    from tendoscope.experiment.recording import header_columns, number_cell, read_table

    meta, header, hline, rows = read_table(path, "estimates")
    if header is None:
        raise InputError(str(path), "no header line", "an estimates file (t, status, q1.., qd1..)")
    cols = header_columns(path, header, hline)
    n = sum(1 for c in cols if c[:1] == "q" and c[1:].isdigit())
    need = ["t", "status"] + [f"q{j}" for j in range(1, n + 1)] + [f"qd{j}" for j in range(1, n + 1)]
    miss = [c for c in need if c not in cols]
    if n == 0 or miss:
        raise InputError(f"{path} line {hline}, column {miss[0] if miss else 'q1'}", "missing",
                         "the columns t, status, q1..qn, qd1..qdn of an estimates file")
    if "basis" in meta:
        meta["basis"] = meta["basis"].split(" (")[0].strip()
    t, q, qd, st = [], [], [], []
    for line, cells in rows:
        cells = cells + [""] * (len(header) - len(cells))

        def num(c, line=line, cells=cells):
            return number_cell(path, line, c, cells[cols[c]], "s" if c == "t" else "-")

        t.append(num("t"))
        q.append([num(f"q{j}") for j in range(1, n + 1)])
        qd.append([num(f"qd{j}") for j in range(1, n + 1)])
        st.append(cells[cols["status"]])
    if not t:
        raise InputError(str(path), "no rows", "at least one estimate")
    return meta, np.array(t), np.array(q).reshape(-1, n), np.array(qd).reshape(-1, n), st
