"""Plausibility limits, strict numbers, bounded and streaming input, robot-file limits
(issue 9, items 3, 4, 5, 7), and the issue's list of tracebacks, one regression test each.
The references are the documented limits (tendoscope.limits) and hand-written files."""

import io
import os
import threading
import warnings

import numpy as np
import pytest

from tendoscope import limits
from tendoscope.cli import main
from tendoscope.errors import InputError
from tendoscope.experiment.recording import RecordingParser, RecordingWarning, load_recording
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.parsing import parse_float, parse_int
from tendoscope.setups import preset

REC = "t,y1,u1\n" + "".join(f"{0.01 * k:.2f},-0.0001,-1.5\n" for k in range(20))
ROBOT = dump_robot(preset("paper-3tendon"))


def _rec(tmp_path, text, name="r.csv", mode="w"):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def _err(capsys, *needles):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tendoscope: error: "), err
    for n in needles:
        assert n in err[0], (n, err[0])
    assert len(err[0]) < 400
    return err[0]


# ------------------------------------------------------------------ strict numbers

@pytest.mark.parametrize("text", ["1_0", "１", "٣", "0x10", "1 0", "", "1e", "--1", "1.0.0"])
def test_parse_float_refuses(text):
    with pytest.raises(ValueError):
        parse_float(text)


@pytest.mark.parametrize("text, v", [("7", 7.0), (" -9.81 ", -9.81), (".5", 0.5), ("1e-3", 1e-3), ("2.5E+4", 2.5e4)])
def test_parse_float_accepts(text, v):
    assert parse_float(text) == v


def test_parse_int_strict():
    assert parse_int("+12") == 12
    for bad in ("1_0", "2.0", "１", ""):
        with pytest.raises(ValueError):
            parse_int(bad)


@pytest.mark.parametrize("argv, field", [
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--tension", "1_0"], "tension[0]"),
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--tension", "１"], "tension[0]"),
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--tension", "٣"], "tension[0]"),
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--n-gauss", "1_0"], "n_gauss"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--input", "sine:tendon=1.5"],
     "input.tendon"),
])
def test_cli_strict_numbers(argv, field, capsys):
    assert main(argv) == 2
    _err(capsys, field)


# ------------------------------------------------------------------ the tracebacks

@pytest.mark.parametrize("argv, field", [
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--n-gauss", "100000"], "n_gauss"),
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--gravity", "0,0,-1e300"], "gravity"),
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--tension", "1e308"], "tension[0]"),
    (["statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--point-force", "0.1,0,0,1e308"], "point_load"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1e9"], "dt_out"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--dt-out", "1e-9"], "dt_out"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--input", "sine:omega=1e9"],
     "input.omega"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1e5", "--dt-out", "1",
      "--integrator", "rk4", "--dt", "1e-6"], "dt"),
    (["estimate", "example", "--substeps", "1000000000"], "substeps"),
])
def test_cli_limits_exit_2(argv, field, capsys):
    assert main(argv) == 2
    _err(capsys, field, "expected")


def test_force_cell_minus_1e308(tmp_path, capsys):
    p = _rec(tmp_path, REC.replace("-1.5\n", "-1e308\n", 1))
    with pytest.raises(InputError, match="column u1.*10000 N"):
        load_recording(p, 1)
    assert main(["estimate", str(p), "--robot", "paper-1tendon", "--basis", "ky=1"]) == 2
    _err(capsys, "column u1")


def test_bad_cell_of_10_mb_echoed_short(tmp_path):
    rows = REC.splitlines()
    rows[5] = "0.04,-0.0001," + "x" * 10_000_000
    p = _rec(tmp_path, "\n".join(rows) + "\n")
    with pytest.raises(InputError, match="line 6") as e:   # a line over the line cap
        load_recording(p, 1)
    assert len(str(e.value)) < 300
    rows[5] = "0.04,-0.0001," + "x" * 1000                  # a long cell within a line: skipped row
    p = _rec(tmp_path, "\n".join(rows) + "\n")
    with pytest.warns(RecordingWarning) as w:
        rec = load_recording(p, 1)
    assert rec.skipped_samples == 1 and max(len(str(m.message)) for m in w) < 400


def test_robot_file_tracebacks(tmp_path):
    with pytest.raises(InputError, match="nested"):
        loads_robot("a = " + "[" * 1000 + "]" * 1000)
    with pytest.raises(InputError, match="rod.L.*digits"):
        loads_robot(ROBOT.replace("L = 0.25", "L = 1" + "0" * 400))
    with pytest.raises(InputError, match="rod.L"):
        loads_robot(ROBOT.replace("L = 0.25", "L = 1e300"))
    with pytest.raises(InputError, match="at most"):
        loads_robot("# " + "x" * (limits.MAX_ROBOT_FILE_BYTES + 1))


def test_robot_name_ansi_escaped(capsys):
    text = ROBOT.replace('name = "paper-3tendon"', 'name = "\\u001b[31mred\\u001b[0m"')
    r = loads_robot(text)
    assert "\x1b" not in r.name and "\\x1b" in r.name


def test_bom_and_crlf(tmp_path):
    r = loads_robot("\ufeff" + ROBOT.replace("\n", "\r\n"))
    assert r == loads_robot(ROBOT)
    p = _rec(tmp_path, b"\xef\xbb\xbf" + REC.replace("\n", "\r\n").encode())
    rec = load_recording(p, 1)
    assert rec.n_samples == 20 and rec.u_a[0, 0] == -1.5


def test_robot_geometry_limits():
    for old, new, field in (("L = 0.25", "L = 1e300", "rod.L"), ("E = 2000000.0", "E = 1.0", "rod.E"),
                            ("rho = 1121.0", "rho = 1e9", "rod.rho")):
        assert old in ROBOT, old
        with pytest.raises(InputError, match=field):
            loads_robot(ROBOT.replace(old, new))
    disk = ROBOT + '\n[[tendon]]\nkind = "disks"\nX = [0.1]\noffsets = [[0.0, 1e300]]\n'
    with pytest.raises(InputError, match=r"tendon\[3\].offsets\[0\]"):
        loads_robot(disk)
    disk = ROBOT + '\n[[tendon]]\nkind = "disks"\nX = [0.1]\noffsets = [[0.0, 0.01]]\nbase_offset = [1e300, 0]\n'
    with pytest.raises(InputError, match="base_offset"):
        loads_robot(disk)


# ------------------------------------------------------------------ recording unit heuristics

@pytest.mark.parametrize("edit, needle", [
    (lambda s: "# gravity: 0, 0, -9810\n" + s, "mm/s^2"),
    (lambda s: s.replace("-1.5\n", "-15000\n"), "millinewtons"),
    (lambda s: "t,y1,u1\n" + "".join(f"{10 * k},-0.0001,-1\n" for k in range(20)), "milliseconds"),
    (lambda s: "t,y1,u1\n" + "".join(f"{10000 * k},-0.0001,-1\n" for k in range(20)), "microseconds"),
    (lambda s: s.replace("0.19,", "100.0,"), "gap"),
    (lambda s: "# markers: 0.5\n" + s.replace("t,y1,u1", "t,y1,u1,m1_x,m1_y,m1_z"), "robot length"),
])
def test_recording_unit_errors(tmp_path, edit, needle):
    p = _rec(tmp_path, edit(REC))
    with pytest.raises(InputError) as e:
        load_recording(p, 1, robot_length=0.25)
    assert needle in str(e.value)


def test_recording_unit_warnings(tmp_path):
    p = _rec(tmp_path, REC.replace("-1.5\n", "-5000\n", 1).replace("0.19,", "1.5,"))
    with pytest.warns(RecordingWarning) as w:
        load_recording(p, 1)
    text = " ".join(str(m.message) for m in w)
    assert "mN" in text and "gap of 1.32 s" in text


def test_gravity_mm_recording_cli(tmp_path, capsys):
    p = _rec(tmp_path, "# gravity: 0, 0, -9810\n" + REC)
    assert main(["estimate", str(p), "--robot", "paper-1tendon", "--basis", "ky=1"]) == 2
    _err(capsys, "mm/s^2")


# ------------------------------------------------------------------ streaming sources

def test_dev_zero_stops_at_line_cap():
    with pytest.raises(InputError, match="more than 65536 characters"):
        load_recording("/dev/zero", 1)


def test_stdin_and_fifo(tmp_path, monkeypatch):
    ref = load_recording(_rec(tmp_path, REC), 1)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(REC.encode())))
    rec = load_recording("-", 1)
    assert np.array_equal(rec.t, ref.t) and np.array_equal(rec.u_a, ref.u_a)
    fifo = str(tmp_path / "fifo")
    os.mkfifo(fifo)

    def writer():
        with open(fifo, "w") as fh:
            for line in REC.splitlines(keepends=True):
                fh.write(line)

    th = threading.Thread(target=writer)
    th.start()
    rec = load_recording(fifo, 1)
    th.join(10)
    assert np.array_equal(rec.y_a, ref.y_a)


def test_row_parser_one_line_at_a_time(tmp_path):
    """The per-row rules without a file (for live sources): same rows as the loader."""
    text = "# gravity: 0, 0, -9.81\n" + REC.replace("t,y1,u1", "t,y1,u1,tip_x,tip_y,tip_z")
    text = text.replace("0.05,-0.0001,-1.5", "0.05,-0.0001,oops").replace("0.07,-0.0001,-1.5", "0.07,,,0.2,0,0")
    ref = load_recording(_rec(tmp_path, text), 1, warn=False)
    parser = RecordingParser("live", 1)
    kinds, act = [], []
    for line in text.splitlines():
        row = parser.feed(line)
        if row is not None:
            kinds.append(row.kind)
            if row.kind == "actuator":
                act.append((row.t, row.y[0], row.u[0]))
    assert kinds.count("bad") == 1 and kinds.count("mocap") == 1 and parser.metadata["gravity"]
    assert np.allclose(np.array(act), np.c_[ref.t, ref.y_a, ref.u_a])
    with pytest.raises(InputError, match="line 23.*strictly increasing"):
        parser.feed("0.0,0,-1")


def test_nonfinite_estimate_exits_3(capsys):
    from types import SimpleNamespace

    from tendoscope.cli.experiment import _estimate_exit
    # the counts come from the report's EstimateStream (tests/test_estimate_streaming.py counts them)
    ok = SimpleNamespace(bad_samples=0, first_bad_t=None, samples=3,
                         summary=lambda: {"estimator": "sdre"}, messages=[])
    assert _estimate_exit(ok) == 0
    bad = SimpleNamespace(bad_samples=2, first_bad_t=1.0, samples=3,
                          summary=lambda: {"estimator": "sdre"}, messages=[])
    assert _estimate_exit(bad) == 3
    _err(capsys, "estimate", "2 of 3 samples", "t = 1 s")


def test_limits_table_in_readme():
    readme = os.path.join(os.path.dirname(__file__), "..", "README.md")
    with open(readme, encoding="utf-8") as fh:
        assert limits.limits_table(markdown=True) in fh.read()


def test_warning_free_good_recording(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_recording(_rec(tmp_path, REC), 1, robot_length=0.25).n_samples == 20
