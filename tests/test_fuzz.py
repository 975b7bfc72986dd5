"""Fuzz suite (issue 9, item 8; issue 20): property-based tests (hypothesis) of the number
parser, the recording parser, the robot-file reader and the live message parser, a seeded
corpus of CLI mutants and a seeded corpus of hostile live messages.

Invariant everywhere: either a documented error (``InputError``; on the command line exit 2
with exactly one ``tendoscope: error:`` line on stderr, or exit 3 for a non-finite result)
or a finite, plausible result -- never another exception, a traceback, a hang, or a
changed file other than the named outputs.

``python tests/test_fuzz.py [N]`` runs N CLI mutants and prints the outcome counts;
``python tests/test_fuzz.py live [N]`` the same for N live messages.
"""

from __future__ import annotations

import collections
import contextlib
import io
import json
import math
import os
import random
import signal
import sys

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tendoscope.errors import InputError
from tendoscope.experiment.recording import RecordingParser, load_recording
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.parsing import is_strict_float, parse_float
from tendoscope.setups import preset

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# ------------------------------------------------------------------ numbers


@FAST
@given(st.text(max_size=30))
def test_parse_float_is_strict(text):
    try:
        v = parse_float(text)
    except ValueError:
        assert not is_strict_float(text)
        return
    assert is_strict_float(text) and text.strip().isascii() and "_" not in text
    assert v == float(text) or (math.isnan(v) and math.isnan(float(text)))


@FAST
@given(st.floats(allow_nan=False))
def test_parse_float_round_trips(x):
    assert parse_float(repr(x)) == x and parse_float(f"{x:.17e}") == x


# ------------------------------------------------------------------ recordings

BASE_REC = ("# gravity: 0, 0, -9.81\n# markers: 0.125\nt,y1,u1,tip_x,tip_y,tip_z,m1_x,m1_y,m1_z\n"
            + "".join(f"{0.01 * k:.2f},-0.0001,-1.5" + (",0.24,0.0,0.02,0.12,0,0.01" if k % 3 == 0 else "") + "\n"
                      for k in range(30)))
NASTY = ["", "nan", "inf", "-inf", "1e308", "-1e308", "1_0", "１", "٣", "0x1", "1e-320", "abc", "\x1b[31m",
         "9" * 80, ",", ",,,,,,,,,,,,", "\ufeff", "#", "-0", "1e5", "-1e4", "0.5", "\x00", " ", "t", "\r"]


def _mutate_lines(text: str, rnd: random.Random, n_ops: int) -> str:
    lines = text.split("\n")
    for _ in range(n_ops):
        i = rnd.randrange(len(lines))
        op = rnd.randrange(6)
        if op == 0:                      # replace one cell
            cells = lines[i].split(",")
            cells[rnd.randrange(len(cells))] = rnd.choice(NASTY)
            lines[i] = ",".join(cells)
        elif op == 1:
            del lines[i]
        elif op == 2:
            lines.insert(i, lines[rnd.randrange(len(lines))])
        elif op == 3:                    # swap two lines
            j = rnd.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == 4:                    # insert random characters
            pos = rnd.randrange(len(lines[i]) + 1)
            lines[i] = lines[i][:pos] + rnd.choice(NASTY) + lines[i][pos:]
        else:                            # scale a number (unit mistakes)
            cells = lines[i].split(",")
            j = rnd.randrange(len(cells))
            with contextlib.suppress(ValueError):
                cells[j] = repr(float(cells[j]) * rnd.choice([1e3, 1e-3, 1e6, -1, 1e300]))
            lines[i] = ",".join(cells)
        if not lines:
            lines = [""]
    return "\n".join(lines)


def _check_recording(rec):
    K, n = rec.y_a.shape
    assert K >= 2 and n == 1 and rec.u_a.shape == (K, n)
    assert np.isfinite(rec.t).all() and np.isfinite(rec.y_a).all() and np.isfinite(rec.u_a).all()
    assert np.all(np.diff(rec.t) > 0) and np.all(rec.u_a <= 0) and np.all(np.abs(rec.u_a) <= 1e4)
    assert rec.tip.shape == (len(rec.mocap_t), 3)


@FAST
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_recording_mutants(tmp_path_factory, seed, n_ops):
    text = _mutate_lines(BASE_REC, random.Random(seed), n_ops)
    p = tmp_path_factory.mktemp("rec") / "r.csv"
    p.write_text(text, encoding="utf-8", newline="")
    try:
        rec = load_recording(p, 1, robot_length=0.25, warn=False)
    except InputError as e:
        assert len(str(e)) < 1000
        return
    _check_recording(rec)


@FAST
@given(st.lists(st.text(max_size=40), max_size=8))
def test_row_parser_arbitrary_lines(lines):
    parser = RecordingParser("live", 1)
    for line in ["t,y1,u1"] + lines:
        try:
            row = parser.feed(line)
        except InputError:
            continue
        if row is not None and row.kind == "actuator":
            assert math.isfinite(row.t) and all(map(math.isfinite, row.y + row.u))


@FAST
@given(st.binary(max_size=300))
def test_recording_random_bytes(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("bytes") / "r.csv"
    p.write_bytes(data)
    try:
        _check_recording(load_recording(p, 1, warn=False))
    except InputError:
        pass


# ------------------------------------------------------------------ robot files

BASE_ROBOT = dump_robot(preset("paper-3tendon")) + (
    '\n[[tendon]]\nkind = "disks"\nX = [0.1, 0.2]\noffsets = [[0.0, 0.01], [0.0, 0.008]]\nmu = 0.1\n')
TOML_NASTY = ["1e300", "-1", "0", "nan", "inf", "1" + "0" * 400, '"x"', "[]", "[[[[[[[[[[1]]]]]]]]]]", "{a=1}",
              "true", "1_000", "0x10", "\"\\u001b[2J\"", "1e-300", "[1,2,3]", "", "=", "[[tendon]]"]


@FAST
@given(st.integers(0, 2**32 - 1), st.integers(1, 4))
def test_robot_file_mutants(seed, n_ops):
    rnd = random.Random(seed)
    lines = BASE_ROBOT.split("\n")
    for _ in range(n_ops):
        i = rnd.randrange(len(lines))
        if "=" in lines[i] and rnd.random() < 0.7:
            key = lines[i].split("=")[0]
            lines[i] = f"{key}= {rnd.choice(TOML_NASTY)}"
        elif rnd.random() < 0.5:
            del lines[i]
        else:
            lines.insert(i, rnd.choice(TOML_NASTY))
    try:
        robot = loads_robot("\n".join(lines))
    except InputError as e:
        assert len(str(e)) < 2000
        return
    assert 1e-3 <= robot.rod.L <= 100 and 1e3 <= robot.rod.E <= 1e12
    assert all(c.isprintable() for c in robot.name)


@FAST
@given(st.text(max_size=200))
def test_robot_file_arbitrary_text(text):
    try:
        loads_robot(text)
    except InputError:
        pass


# ------------------------------------------------------------------ bags (MCAP, HDF5)

SOME = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                         HealthCheck.function_scoped_fixture])
_BAG: dict = {}


def _small_rec():
    from tendoscope.experiment.recording import Recording

    t = 0.01 * np.arange(12)
    return Recording(t, -1e-4 * np.ones((12, 1)), -np.ones((12, 1)), t[::2] + 0.001, 0.2 * np.ones((6, 3)))


def _check_bag_result(rec):
    assert np.isfinite(rec.t).all() and np.all(np.diff(rec.t) > 0)
    assert np.isfinite(rec.y_a).all() and np.isfinite(rec.u_a).all() and np.all(rec.u_a <= 0)


def _mutate_bytes(base: bytes, rnd: random.Random, n_ops: int) -> bytes:
    """Byte-level edits: a changed byte, a deleted or inserted run, a truncation."""
    data = bytearray(base)
    for _ in range(n_ops):
        if not data:
            break
        op, i = rnd.randrange(4), rnd.randrange(len(data))
        if op == 0:
            data[i] = rnd.randrange(256)
        elif op == 1:
            del data[i:i + rnd.randrange(1, 64)]
        elif op == 2:
            data[i:i] = bytes(rnd.randrange(256) for _ in range(rnd.randrange(1, 16)))
        else:
            data = data[:i]
    return bytes(data)


@SOME
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_mcap_reader_mutants(tmp_path_factory, seed, n_ops):
    """Byte-level mutants of a valid bag: a checked recording or an InputError, nothing else."""
    bags = __import__("pytest").importorskip("tendoscope.experiment.bags")
    __import__("pytest").importorskip("mcap_ros2")
    if "mcap" not in _BAG:
        p = tmp_path_factory.mktemp("bag") / "base.mcap"
        bags.write_mcap(p, _small_rec())
        _BAG["mcap"] = p.read_bytes()
    p = tmp_path_factory.mktemp("bagm") / "m.mcap"
    p.write_bytes(_mutate_bytes(_BAG["mcap"], random.Random(seed), n_ops))
    try:
        rec = bags.read_any(p)
    except InputError as e:
        assert "\n" not in str(e) and len(str(e)) < 5000
        return
    _check_bag_result(rec)


H5_VALUES = st.sampled_from(["float", "int", "str", "compound", "group", "empty", "3d", "nan", "bool", "huge",
                             "link"])


@SOME
@given(st.lists(H5_VALUES, min_size=3, max_size=3), st.integers(1, 20))
def test_hdf5_reader_layouts(tmp_path_factory, kinds, K):
    """Datasets of every kind at the default paths: a checked recording or an InputError."""
    __import__("pytest").importorskip("h5py")
    from tendoscope.experiment import bags

    p = tmp_path_factory.mktemp("h5") / "r.h5"
    write_h5_layout(p, kinds, K)
    try:
        rec = bags.read_any(p)
    except InputError as e:
        assert "\n" not in str(e) and len(str(e)) < 5000
        return
    _check_bag_result(rec)


def write_h5_layout(p, kinds, K) -> None:
    """An HDF5 file with the datasets t, y, u at the default paths, each of the given kind."""
    import h5py

    with h5py.File(p, "w") as fh:
        for name, kind in zip(("/actuator/t", "/actuator/y", "/actuator/u"), kinds, strict=True):
            base = {"/actuator/t": 0.01 * np.arange(K), "/actuator/y": -1e-4 * np.ones((K, 1)),
                    "/actuator/u": -np.ones((K, 1))}[name]
            if kind == "float":
                fh[name] = base
            elif kind == "int":
                fh[name] = np.round(base).astype(int)
            elif kind == "str":
                fh[name] = np.array([b"x"] * K)
            elif kind == "compound":
                fh[name] = np.zeros(K, dtype=[("a", "f8"), ("b", "i2")])
            elif kind == "group":
                fh.create_group(name)
            elif kind == "empty":
                fh[name] = np.zeros((0,))
            elif kind == "3d":
                fh[name] = np.zeros((K, 2, 2))
            elif kind == "nan":
                fh[name] = np.full(base.shape, np.nan)
            elif kind == "bool":
                fh[name] = np.ones(base.shape, dtype=bool)
            elif kind == "huge":
                fh.create_dataset(name, shape=(10**9,), dtype="f8", chunks=(4096,))
            else:
                fh[name] = h5py.SoftLink("/nowhere")


# ------------------------------------------------------------------ sweep specs

SPEC_KEYS = ["sweep", "plant", "scenario", "sensors", "estimator", "mismatch", "load", "grid", "name", "rate",
             "duration", "E", "Q", "basis", "robot", "tendons", "kind", "gravity", "substeps", "x0", "tip_mass",
             "mocap_sigma", "input", "seed", "rtol", "plant.basis", "a"]
SPEC_LEAVES = st.one_of(st.sampled_from([0, 1, -1, 2**70, 1e300, -1e300, math.inf, math.nan, 1e-300, 0.5, 1e9,
                                         "", "ky=1", "ky=2,,", "paper-1tendon", "nope", "gvs", "elastica",
                                         "statics", "sine:amp=1e9", True, [], [1, 1], [0, 0, -9.81]]),
                        st.floats(), st.integers(), st.text(max_size=10))
SPEC_VALUES = st.recursive(SPEC_LEAVES, lambda c: st.lists(c, max_size=4)
                           | st.dictionaries(st.sampled_from(SPEC_KEYS), c, max_size=4), max_leaves=12)


@SOME
@given(st.dictionaries(st.sampled_from(SPEC_KEYS), SPEC_VALUES, max_size=5))
def test_sweep_spec_arbitrary(data):
    """Any parsed TOML: a spec whose every task is plausible, or an InputError."""
    from tendoscope.sweep.spec import parse_spec

    try:
        spec = parse_spec(data)
    except InputError as e:
        assert "\n" not in str(e).strip()
        return
    _check_spec(spec)


def _check_spec(spec):
    from tendoscope.limits import MAX_SWEEP_TASKS

    assert spec.n_tasks <= MAX_SWEEP_TASKS
    assert 0 < spec.base["scenario.duration"] * spec.base["sensors.rate"] <= 1e6


# ------------------------------------------------------------------ CLI corpus

CLI_NASTY = NASTY + ["rec.mcap", "rec.h5", "out.h5", "out.csv", "y=/tendons:effort", "t=/actuator/y",
                     "T=/x", "log", "1e300", "1,2", "0,0,-9.81", "0,0,-9810", "ky=1", "ky=99", "tx=0,ky=1", "paper-1tendon",
                     "--json", "--force", "sine:omega=1e9", "constant:amp=1e9", "-1", "100000", "2.5",
                     "/dev/null", "/dev/stdout", "DIR", "OUT.png", "robot.toml", "rec.csv"]

BASES = [
    ["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--tension", "2", "--json"],
    ["statics", "--robot", "paper-3tendon", "--basis", "ky=1,kz=1", "--tension", "1,0,0",
     "--gravity", "0,0,-9.81", "--point-force", "0.25,0,0,0.01", "--n-gauss", "10", "--json"],
    ["statics", "--robot", "robot.toml", "--basis", "ky=1", "--tension", "1,0,0"],
    ["robot", "show", "robot.toml"],
    ["robot", "export", "paper-3tendon"],
    ["simulate", "--robot", "paper-1tendon", "--basis", "ky=1,ex=0", "--duration", "0.02", "--dt-out",
     "0.01", "--input", "constant:amp=1", "--json", "--plot", "OUT.png"],
    ["estimate", "rec.csv", "--robot", "paper-1tendon", "--basis", "ky=1", "--json", "--out", "est.csv"],
    ["observability", "--robot", "paper-1tendon", "--basis", "ky=1", "--json"],
    ["convert", "rec.csv", "-o", "out.h5"],
    ["convert", "rec.mcap", "-o", "out.csv", "--overwrite"],
    ["convert", "rec.h5", "-o", "out.mcap", "--map", "t=/actuator/t"],
]


OPTIONS = {"statics": ["--tension", "--gravity", "--point-force", "--n-gauss", "--basis", "--robot"],
           "simulate": ["--duration", "--dt-out", "--input", "--gravity", "--n-gauss", "--plot", "--basis",
                        "--robot", "--rtol", "--atol"],
           "estimate": ["--robot", "--basis", "--gravity", "--Q", "--R", "--alpha", "--substeps", "--out",
                        "--plot", "--n-gauss"],
           "observability": ["--alpha", "--max-tension", "--levels", "--basis", "--robot"],
           "convert": ["--map", "--time", "--sync", "--robot", "-o"],
           "robot": []}


def _cli_mutant(rnd: random.Random) -> list[str]:
    """A base command with 1-3 edits, mostly to option values (so most mutants get past
    argparse and exercise the library's checks)."""
    argv = list(rnd.choice(BASES))
    for _ in range(rnd.randint(1, 3)):
        values = [i for i in range(1, len(argv)) if not argv[i].startswith("--")]
        r = rnd.random()
        if r < 0.7 and values:                       # replace a value (or the positional)
            argv[rnd.choice(values)] = rnd.choice(CLI_NASTY)
        elif r < 0.85 and OPTIONS[argv[0]]:          # add an option with a nasty value
            argv += [rnd.choice(OPTIONS[argv[0]]), rnd.choice(CLI_NASTY)]
        elif r < 0.95 and len(argv) > 2:             # drop a token
            del argv[rnd.randrange(1, len(argv))]
        else:                                        # insert a raw token anywhere
            argv.insert(rnd.randrange(1, len(argv) + 1), rnd.choice(CLI_NASTY))
    return argv


def _finite_json(obj) -> bool:
    if isinstance(obj, dict):
        return all(_finite_json(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite_json(v) for v in obj)
    return not isinstance(obj, float) or math.isfinite(obj)


def _snapshot(d):
    return {f: (os.path.getsize(os.path.join(d, f)), os.path.getmtime(os.path.join(d, f)))
            for f in os.listdir(d) if os.path.isfile(os.path.join(d, f))}


def run_cli_corpus(n: int, seed: int, workdir: str, strict: bool = True, timeout: int = 60) -> collections.Counter:
    """Run ``n`` seeded CLI mutants in ``workdir``; returns outcome counts; raises
    AssertionError on any violation of the invariant (``strict=False``: counts it as
    ``BAD: ...`` and goes on, for the outcome table of ``python tests/test_fuzz.py``)."""
    from tendoscope.cli import main

    os.makedirs(os.path.join(workdir, "DIR"), exist_ok=True)
    with open(os.path.join(workdir, "robot.toml"), "w") as fh:
        fh.write(dump_robot(preset("paper-3tendon")))
    with open(os.path.join(workdir, "rec.csv"), "w") as fh:
        fh.write("t,y1,u1,tip_x,tip_y,tip_z\n" + "".join(
            f"{0.01 * k:.2f},-0.0001,-1.0,0.25,0,0.001\n" for k in range(30)))
    with contextlib.suppress(ImportError):
        from tendoscope.experiment import bags

        rec = load_recording(os.path.join(workdir, "rec.csv"), warn=False)
        bags.write_mcap(os.path.join(workdir, "rec.mcap"), rec)
        bags.write_hdf5(os.path.join(workdir, "rec.h5"), rec)
    counts: collections.Counter = collections.Counter()
    rnd = random.Random(seed)
    old = os.getcwd()
    os.chdir(workdir)

    def alarm(signum, frame):
        raise TimeoutError("hang")

    prev = signal.signal(signal.SIGALRM, alarm)
    try:
        for _ in range(n):
            argv = _cli_mutant(rnd)
            before = _snapshot(workdir)
            out, err = io.StringIO(), io.StringIO()
            signal.alarm(timeout)
            try:
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                    rc = main(argv)
            except Exception as e:   # noqa: BLE001  (an escaped exception is a bad outcome)
                if strict:
                    raise
                counts[f"BAD: {type(e).__name__} escaped"] += 1
                continue
            finally:
                signal.alarm(0)
            try:
                _judge(argv, rc, out, err, before, _snapshot(workdir), counts)
            except AssertionError as e:
                if strict:
                    raise
                counts["BAD: " + _bad_kind(e)] += 1
    finally:
        signal.signal(signal.SIGALRM, prev)
        os.chdir(old)
    return counts


def _bad_kind(e: AssertionError) -> str:
    a = e.args[0] if e.args else None
    if isinstance(a, tuple) and len(a) >= 2:
        txt = str(a[-1])
        if "Traceback" in txt:
            return "traceback " + (txt.strip().splitlines() or ["?"])[-1].split(":")[0]
        return f"{a[0][0] if isinstance(a[0], list) else '?'} invariant"
    return "invariant"


def _judge(argv, rc, out, err, before, after, counts) -> None:
    """Assert the invariant for one mutant's outcome and count it."""
    changed = {f for f in after if before.get(f) != after[f]}
    named = {argv[i + 1] for i, a in enumerate(argv[:-1]) if a in ("--out", "--plot", "-o")}
    assert changed <= named, (argv, changed)
    errs = [ln for ln in err.getvalue().splitlines() if ln.startswith("tendoscope: error:")]
    assert "Traceback" not in err.getvalue(), (argv, err.getvalue())
    if rc == 0:
        text = out.getvalue()
        if "--json" in argv and argv[0] != "robot" and text.strip().startswith("{"):
            assert _finite_json(json.loads(text)), argv
        assert not errs, (argv, errs)
        counts["ok (exit 0)"] += 1
    elif rc == 2:
        lines = err.getvalue().strip().splitlines()
        usage = len(lines) == 1 and lines[0].startswith("tendoscope ") and ": error: " in lines[0]
        assert usage or len(errs) == 1, (argv, err.getvalue())
        counts["usage error (argparse, exit 2)" if usage else "documented error (exit 2)"] += 1
    elif rc == 3:
        assert len(errs) == 1, (argv, err.getvalue())
        counts["non-finite result (exit 3)"] += 1
    elif rc == 1 and argv[0] == "observability":
        counts["not detectable (observability exit 1)"] += 1
    else:
        raise AssertionError((argv, rc, err.getvalue()))


def test_cli_corpus(tmp_path):
    counts = run_cli_corpus(60, seed=9, workdir=str(tmp_path))
    assert sum(counts.values()) == 60 and counts["documented error (exit 2)"] > 0


# ------------------------------------------------------------------ live messages (issue 20)
#
# Invariant of tendoscope.live: any message is either no output (a header, comment, blank or
# end message), a counted skip under one of SKIP_REASONS, a mocap row, or an estimate whose
# numbers are finite and plausible with a documented status -- never an exception.

LIVE_STATUSES = {"ok", "gain_fallback", "no_gain", "reset", "diverged"}
_LIVE = {}


def _live_model():
    if "model" not in _LIVE:
        from tendoscope.model.gvs import GVSModel, Loads

        _LIVE["model"] = GVSModel(preset("prototype"), "ky=3,ex=0", Loads(gravity=(0, 0, -9.81)))
    return _LIVE["model"]


def _live_outcome(live, text, address=None) -> str:
    """Feed one message; the outcome category (AssertionError on a violation)."""
    from tendoscope.live.rows import SKIP_REASONS

    st0 = live.stats
    before = (dict(st0.skipped), st0.mocap, st0.samples)
    rec = live.handle(text, address=address)   # must not raise, whatever the text
    st1 = live.stats
    if rec is not None:
        assert rec["status"] in LIVE_STATUSES, rec
        assert all(math.isfinite(v) for v in rec["q"] + rec["qdot"] + rec["tip"]), rec
        assert live.plausible(rec["q"]), rec
        assert st1.samples == before[2] + 1
        return f"estimate ({rec['status']})"
    new = [r for r in SKIP_REASONS if st1.skipped[r] != before[0][r]]
    assert len(new) <= 1 and st1.samples == before[2], (text[:200], new)
    if new:
        return f"skipped ({new[0]})"
    if st1.mocap != before[1]:
        return "mocap row"
    return "no output (header, comment, blank, end)"


def _live_messages(rnd: random.Random):
    """One hostile or ordinary message (text) from a seeded generator."""
    t = rnd.choice([rnd.uniform(0, 10), 0.0, -1.0, 1e300, -1e300, 1e-300, rnd.randrange(0, 1000) * 0.01])
    good = {"t": t, "y": [rnd.uniform(-0.02, 0.0)], "u": [rnd.uniform(-3000.0, 0.0)]}
    k = rnd.randrange(12)
    if k == 0:
        return json.dumps(good)
    if k == 1:                                   # a field replaced by anything
        key = rnd.choice(["t", "y", "u", "T", "tip", "seq", "sent", "sender", "end"])
        good[key] = rnd.choice([None, True, "x", [], {}, [1, 2, 3], -1, 2**70, 1e308, "nan", [None], [[0.0]]])
        return json.dumps(good)
    if k == 2:                                   # deep nesting
        d = rnd.choice([3, 5, 50, 2000])
        o, c = rnd.choice([("[", "]"), ('{"a":', "}")])
        return o * d + "0" + c * d
    if k == 3:                                   # long numbers
        return '{"t": 0.5, "y": [' + "9" * rnd.choice([20, 64, 65, 400, 5000]) + '], "u": [-1]}'
    if k == 4:                                   # random bytes as text
        return bytes(rnd.randrange(256) for _ in range(rnd.randrange(200))).decode("utf-8", "replace")
    if k == 5:                                   # CSV row or header
        return rnd.choice(["t,foo", "t,y1,u1", "t,y1,T1,tip_x,tip_y,tip_z", "t,y1,u1,u1", "t,y1",
                           f"{t},-0.001,-1", f"{t},,", f"{t},1,1", f"{t},-0.001,-1,0.2,0,0", "1,2,3,4,5,6,7,8"])
    if k == 6:                                   # a character-level mutation of a good message
        m = list(json.dumps(good))
        for _ in range(rnd.randrange(1, 5)):
            m[rnd.randrange(len(m))] = rnd.choice('{}[]",:0123456789-eE.ntfx ')
        return "".join(m)
    if k == 7:
        return rnd.choice(["", "#", "# comment", "{}", "[]", "null", '{"end": true}', '{"end": 1}', "\x00" * 70_000,
                           "{" * 70_000])
    if k == 8:                                   # mocap rows
        return json.dumps({"t": t, "tip": [rnd.uniform(-1, 1) for _ in range(3)]})
    if k == 9:                                   # tensions, a duplicate stamp
        return json.dumps({"t": t, "y": good["y"], "T": [rnd.uniform(-1, 100)], "seq": rnd.randrange(10**6)})
    if k == 10:
        return json.dumps({**good, "sender": rnd.choice(["a", "b"]), "sent": rnd.uniform(0, 2e9)})
    return json.dumps({"t": rnd.uniform(0, 1), "y": [rnd.uniform(-1, 1)], "u": [rnd.uniform(-2e4, 2e4)]})


def run_live_corpus(n: int, seed: int) -> collections.Counter:
    """``n`` seeded messages through one :class:`~tendoscope.live.engine.LiveEstimator`
    (two UDP-like source addresses); outcome counts by category."""
    from tendoscope.live.engine import LiveEstimator

    rnd = random.Random(seed)
    live = LiveEstimator(_live_model(), warn=lambda m: None)
    counts: collections.Counter = collections.Counter()
    for _ in range(n):
        addr = rnd.choice(["127.0.0.1:5000"] * 9 + ["127.0.0.1:6000"])
        live.ended = False
        counts[_live_outcome(live, _live_messages(rnd), addr)] += 1
    return counts


def test_live_corpus():
    counts = run_live_corpus(400, seed=20)
    assert sum(counts.values()) == 400
    assert counts["skipped (bad)"] > 50 and any(k.startswith("estimate") for k in counts)


@FAST
@given(st.text(max_size=300))
def test_live_parse_message_never_raises(text):
    from tendoscope.live.rows import parse_message

    kind, _ = parse_message(text)
    assert kind in ("json", "csv", "comment", "empty", "bad")


_JSON = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
                     lambda c: st.lists(c, max_size=4) | st.dictionaries(
                         st.sampled_from(["t", "y", "u", "T", "tip", "seq", "sent", "sender", "end", "x"]), c,
                         max_size=5), max_leaves=30)


@FAST
@given(_JSON)
def test_live_json_values_never_raise(obj):
    from tendoscope.live.engine import LiveEstimator

    live = _LIVE.get("live")
    if live is None:
        live = _LIVE["live"] = LiveEstimator(_live_model(), warn=lambda m: None)
    live.ended = False
    _live_outcome(live, json.dumps(obj, allow_nan=True))


# ------------------------------------------------------------------ outcome counts by category
#
# Seeded corpora of every reader (benchmarks/fuzz_report.py prints their counts): each case
# ends in one of CATEGORIES; the invariant is that no case is a traceback, a hang or an
# invariant violation.

DOCUMENTED, USAGE, FINITE = "documented error", "usage error", "finite result"
TRACEBACK, HANG, INVARIANT = "traceback", "hang", "invariant violation"
CATEGORIES = (DOCUMENTED, USAGE, FINITE, TRACEBACK, HANG, INVARIANT)


def fuzz_outcome(fn, check, timeout: int = 60) -> tuple[str, str]:
    """``(category, detail)`` of one case: ``fn()`` under a ``timeout`` [s] alarm, then
    ``check(result)``. A one-line :class:`InputError` is a documented error."""
    def alarm(signum, frame):
        raise TimeoutError("hang")

    prev = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(timeout)
    try:
        r = fn()
    except InputError as e:
        ok = "\n" not in str(e).strip() and len(str(e)) < 5000
        return (DOCUMENTED, "InputError") if ok else (INVARIANT, "multi-line or huge error text")
    except TimeoutError:
        return HANG, f"over {timeout} s"
    except Exception as e:   # noqa: BLE001  (any other exception is a bad outcome)
        return TRACEBACK, type(e).__name__
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, prev)
    try:
        check(r)
    except AssertionError as e:
        return INVARIANT, str(e)[:80]
    return FINITE, "checked"


def _robot_mutant(rnd: random.Random, n_ops: int) -> str:
    lines = BASE_ROBOT.split("\n")
    for _ in range(n_ops):
        i = rnd.randrange(len(lines))
        if "=" in lines[i] and rnd.random() < 0.7:
            lines[i] = f"{lines[i].split('=')[0]}= {rnd.choice(TOML_NASTY)}"
        elif rnd.random() < 0.5:
            del lines[i]
        else:
            lines.insert(i, rnd.choice(TOML_NASTY))
    return "\n".join(lines)


def _check_robot(robot):
    assert 1e-3 <= robot.rod.L <= 100 and 1e3 <= robot.rod.E <= 1e12
    assert all(c.isprintable() for c in robot.name)


SPEC_NASTY = [0, 1, -1, 2**70, 1e300, -1e300, math.inf, math.nan, 1e-300, 0.5, 1e9, 1e6, "", "ky=1", "ky=2,,",
              "paper-1tendon", "nope", "gvs", "elastica", "statics", "sine:amp=1e9", True, [], [1, 1],
              [0, 0, -9.81], [[1], [1, 2, 3]], list(range(400)), {"a": 1}]


def _spec_mutant(rnd: random.Random, n_ops: int) -> dict:
    """The shipped example sweep spec with leaves replaced, keys deleted or added, axes grown
    or a value nested deeply."""
    import copy
    import tomllib

    from tendoscope.experiment.synthetic import data_path

    if "spec" not in _BAG:
        with open(data_path("sweep-example.toml"), "rb") as fh:
            _BAG["spec"] = tomllib.load(fh)
    spec = copy.deepcopy(_BAG["spec"])
    for _ in range(n_ops):
        table = spec[rnd.choice(list(spec))] if spec and rnd.random() < 0.9 else spec
        if not isinstance(table, dict) or not table:
            continue
        key = rnd.choice(list(table))
        op = rnd.randrange(5)
        if op == 0:
            table[key] = copy.deepcopy(rnd.choice(SPEC_NASTY))
        elif op == 1:
            del table[key]
        elif op == 2:
            table[rnd.choice(SPEC_KEYS)] = copy.deepcopy(rnd.choice(SPEC_NASTY))
        elif op == 3:
            v: object = 1.0
            for _ in range(rnd.choice([2, 20, 3000])):
                v = [v]
            table[key] = v
        else:   # grow a grid axis
            g = spec.setdefault("grid", {})
            if isinstance(g, dict):
                g[rnd.choice(list(g) or ["estimator.Q"])] = [float(i) for i in range(rnd.choice([2, 50, 10**4]))]
    return spec


def run_reader_corpus(surface: str, n: int, seed: int, workdir: str, timeout: int = 60) -> collections.Counter:
    """``n`` seeded cases of one reader, outcome counts by ``"category: detail"``. Surfaces:
    ``recording`` (line mutants of a CSV), ``recording-bytes`` (random bytes), ``robot``
    (robot-file mutants), ``mcap`` (byte mutants of a bag), ``hdf5`` (dataset kinds),
    ``sweep`` (spec mutants)."""
    from tendoscope.experiment import bags

    rnd = random.Random(seed)
    counts: collections.Counter = collections.Counter()
    os.makedirs(workdir, exist_ok=True)
    if surface == "mcap" and "mcap" not in _BAG:
        base = os.path.join(workdir, "base.mcap")
        bags.write_mcap(base, _small_rec())
        with open(base, "rb") as fh:
            _BAG["mcap"] = fh.read()
    for i in range(n):
        p = os.path.join(workdir, f"case{i % 2}")
        if surface == "recording":
            with open(p, "w", encoding="utf-8", newline="") as fh:
                fh.write(_mutate_lines(BASE_REC, rnd, rnd.randint(1, 6)))
            case = (lambda p=p: load_recording(p, 1, robot_length=0.25, warn=False)), _check_recording
        elif surface == "recording-bytes":
            with open(p, "wb") as fh:
                fh.write(bytes(rnd.randrange(256) for _ in range(rnd.randrange(300))))
            case = (lambda p=p: load_recording(p, 1, warn=False)), _check_recording
        elif surface == "robot":
            text = _robot_mutant(rnd, rnd.randint(1, 4))
            case = (lambda text=text: loads_robot(text)), _check_robot
        elif surface == "mcap":
            p += ".mcap"
            with open(p, "wb") as fh:
                fh.write(_mutate_bytes(_BAG["mcap"], rnd, rnd.randint(1, 6)))
            case = (lambda p=p: bags.read_any(p)), _check_bag_result
        elif surface == "hdf5":
            p += ".h5"
            write_h5_layout(p, [rnd.choice(H5_VALUES_LIST) for _ in range(3)], rnd.randint(1, 20))
            case = (lambda p=p: bags.read_any(p)), _check_bag_result
        elif surface == "sweep":
            from tendoscope.sweep.spec import parse_spec

            data = _spec_mutant(rnd, rnd.randint(1, 4))
            case = (lambda data=data: parse_spec(data)), _check_spec
        else:
            raise ValueError(surface)
        cat, detail = fuzz_outcome(*case, timeout=timeout)
        counts[f"{cat}: {detail}"] += 1
    return counts


H5_VALUES_LIST = ["float", "int", "str", "compound", "group", "empty", "3d", "nan", "bool", "huge", "link"]
READER_SURFACES = ("recording", "recording-bytes", "robot", "mcap", "hdf5", "sweep")


def test_reader_corpora_have_no_bad_outcome(tmp_path):
    __import__("pytest").importorskip("h5py")
    __import__("pytest").importorskip("mcap_ros2")
    for surface in READER_SURFACES:
        c = run_reader_corpus(surface, 12, seed=20, workdir=str(tmp_path / surface))
        bad = {k: v for k, v in c.items() if k.split(":")[0] in (TRACEBACK, HANG, INVARIANT)}
        assert sum(c.values()) == 12 and not bad, (surface, bad)


if __name__ == "__main__":
    import tempfile

    if sys.argv[1:2] == ["live"]:   # python tests/test_fuzz.py live [N [SEED]]
        c = run_live_corpus(int(sys.argv[2]) if len(sys.argv) > 2 else 5000,
                            int(sys.argv[3]) if len(sys.argv) > 3 else 20)
        print(json.dumps(dict(sorted(c.items())), indent=1))
        sys.exit(0)
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 300
    with tempfile.TemporaryDirectory() as d:
        c = run_cli_corpus(n, seed=int(sys.argv[2]) if len(sys.argv) > 2 else 9, workdir=d, strict=False,
                           timeout=600)
    print(json.dumps(dict(c), indent=1))
