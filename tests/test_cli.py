"""The ``tendoscope`` command line, run in-process (plus one subprocess run)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tendoscope import cli
from tendoscope.cli import Command, common, main
from tendoscope.model.robotfile import loads_robot
from tendoscope.setups import preset

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robots" / "paper-3tendon.toml"


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def statics_json(capsys, *argv):
    rc, out, err = run(capsys, "statics", *argv, "--json")
    assert rc == 0, err
    return json.loads(out)


def test_statics_json_keys_and_shapes(capsys):
    d = statics_json(capsys, "--robot", "paper-1tendon", "--basis", "ky=2", "--tension", "1")
    for key in ("q", "tip_position", "tendon_length_change", "shape", "converged", "iterations",
                "basis", "robot", "units"):
        assert key in d
    assert len(d["q"]) == 3 and d["basis"] == "ky=2" and d["robot"] == "paper-1tendon"
    assert d["converged"] is True and isinstance(d["iterations"], int)
    assert len(d["tip_position"]) == 3 and len(d["tendon_length_change"]) == 1
    assert len(d["shape"]) == common.SHAPE_STATIONS and all(len(row) == 4 for row in d["shape"])
    assert d["shape"][0] == [0.0, 0.0, 0.0, 0.0]
    assert d["shape"][-1][0] == pytest.approx(0.25)
    # the shape uses its own uniform grid: same tip up to the quadrature error (~microns)
    assert d["shape"][-1][1:] == pytest.approx(d["tip_position"], abs=2e-5)
    assert d["units"]["tip_position"].startswith("m")
    # tendon 1 sits at +z (90 deg): pulling it bends the tip toward +z and shortens its path
    x, y, z = d["tip_position"]
    assert z > 0.02 and abs(y) < 1e-9 and 0 < x < 0.25
    assert d["tendon_length_change"][0] < 0


def test_small_tension_matches_beam_theory(capsys):
    """Euler-Bernoulli: kappa(X) = T r(X) / (E I(X)), z_tip = int_0^L (L - X) kappa dX."""
    T, L, E, rb, rt = 0.01, 0.25, 2e6, 0.0125, 0.003
    n = 20000
    z = 0.0
    for i in range(n):  # midpoint rule
        X = (i + 0.5) * L / n
        r = rb + (rt - rb) * X / L
        z += (L - X) * T * r / (E * math.pi * r**4 / 4) * (L / n)
    d = statics_json(capsys, "--robot", "paper-1tendon", "--basis", "ky=6", "--tension", T)
    assert d["tip_position"][2] == pytest.approx(z, rel=5e-3)


def test_statics_human_output(capsys):
    rc, out, err = run(capsys, "statics", "--robot", "paper-3tendon", "--basis", "ky=2,kz=2,ex=0",
                       "--tension", "2,0,0", "--gravity", "0,0,-9.81", "--point-force", "0.25,0,0,-0.01")
    assert rc == 0, err
    assert "mm" in out and "converged" in out
    for label in ("ky0", "kz2", "ex0", "tendon1", "tendon3", "rad"):
        assert label in out


def test_gravity_accepts_leading_minus(capsys):
    a = statics_json(capsys, "--robot", "paper-1tendon", "--basis", "ky=1", "--gravity", "-1,0,-9.81")
    assert a["converged"] and a["tip_position"][0] < 0.25


def test_no_load_stays_straight(capsys):
    d = statics_json(capsys, "--robot", "paper-1tendon", "--basis", "ky=2")
    assert d["tip_position"] == pytest.approx([0.25, 0.0, 0.0], abs=1e-12)


def test_example_file_equals_preset(capsys):
    args = ("--basis", "ky=2,kz=2,ex=0", "--tension", "2,0.5,0", "--gravity", "0,0,-9.81")
    a = statics_json(capsys, "--robot", "paper-3tendon", *args)
    b = statics_json(capsys, "--robot", EXAMPLE, *args)
    assert b["robot"] == "paper-3tendon"
    assert b["q"] == pytest.approx(a["q"], rel=1e-12, abs=1e-15)
    assert b["tip_position"] == pytest.approx(a["tip_position"], rel=1e-12, abs=1e-15)


def test_robot_export_and_show(capsys, tmp_path):
    rc, out, _ = run(capsys, "robot", "export", "paper-3tendon")
    assert rc == 0 and loads_robot(out) == preset("paper-3tendon")
    path = tmp_path / "r.toml"
    path.write_text(out)
    rc, out, _ = run(capsys, "robot", "show", path)
    assert rc == 0 and "paper-3tendon" in out and "250 mm" in out and "210 deg" in out


OUTSIDE = """\
[rod]
L = 0.25
E = 2.0e6
nu = 0.5
rho = 1121.0
[rod.radius]
kind = "taper"
r_base = 0.0125
r_tip = 0.003
[[tendon]]
kind = "linear"
y0 = 0.0
z0 = 0.01
y1 = 0.0
z1 = 0.01
"""


@pytest.mark.parametrize("argv, field", [
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--tension", "-1"], "tension[0]"),
    (["--robot", "paper-3tendon", "--basis", "ky=2", "--tension", "1,-2,0"], "tension[1]"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--tension", "nan"], "tension[0]"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--tension", "inf"], "tension[0]"),
    (["--robot", "paper-3tendon", "--basis", "ky=2", "--tension", "1,2"], "tension"),
    (["--robot", "paper-1tendon", "--basis", "kq=1"], "basis mode"),
    (["--robot", "paper-1tendon", "--basis", "ky=-1"], "basis.ky"),
    (["--robot", "paper-1tendon", "--basis", ""], "basis"),
    (["--robot", "paper-1tendon", "--basis", ","], "basis"),
    (["--robot", "paper-9tendon", "--basis", "ky=2"], "robot"),
    (["--robot", "nowhere.toml", "--basis", "ky=2"], "robot"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--gravity", "0,0"], "gravity"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--gravity", "0,-inf,0"], "gravity[1]"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--point-force", "0.1,0,nan,0"], "point_force[0].fy"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--point-force", "0.5,0,0,1"], "point_load.X"),
    (["--robot", "paper-1tendon", "--basis", "ky=2", "--n-gauss", "0"], "n_gauss"),
])
def test_user_mistakes_exit_2_with_one_line(capsys, argv, field):
    rc, out, err = run(capsys, "statics", *argv)
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"tendoscope: error: {field}: got ")
    assert ", expected " in lines[0]


def test_tendon_outside_cross_section_in_file(capsys, tmp_path):
    path = tmp_path / "outside.toml"
    path.write_text(OUTSIDE)
    rc, out, err = run(capsys, "statics", "--robot", path, "--basis", "ky=2")
    assert rc == 2 and out == ""
    assert err.startswith(f"tendoscope: error: {path}: tendon[0]: got ")
    assert "inside the cross-section" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv", [[], ["frobnicate"], ["robot"], ["statics", "--robot", "paper-1tendon"]])
def test_usage_errors_exit_2(capsys, argv):
    rc, _, err = run(capsys, *argv)
    assert rc == 2 and "error" in err and "Traceback" not in err


def test_help_documents_units_and_frames(capsys):
    rc, out, _ = run(capsys, "statics", "--help")
    assert rc == 0
    for text in ("u_a = -T", "+x", "origin", "local cross-section", "[N]", "[m/s^2]"):
        assert text in out


def test_not_converged_exits_2_after_printing_json(capsys, monkeypatch):
    import tendoscope.simulation.statics as statics

    real = statics.solve_statics

    def failing(model, u_a, *a, **kw):
        res = real(model, u_a, *a, **kw)
        res.converged, res.message = False, "statics did not converge"
        return res

    monkeypatch.setattr(statics, "solve_statics", failing)
    rc, out, err = run(capsys, "statics", "--robot", "paper-1tendon", "--basis", "ky=1", "--json")
    assert rc == 2
    assert json.loads(out)["converged"] is False
    assert "did not converge" in err
    rc, out, err = run(capsys, "statics", "--robot", "paper-1tendon", "--basis", "ky=1")
    assert rc == 2 and "NOT CONVERGED" in out


def test_commands_can_be_added(capsys, monkeypatch):
    def register(sub):
        p = sub.add_parser("hello", help="say hello")
        p.add_argument("--who", default="world")
        return p

    def run_hello(args):
        print(f"hello {args.who}")
        return 0

    monkeypatch.setattr(cli, "COMMANDS", [*cli.COMMANDS, Command("hello", register, run_hello)])
    assert run(capsys, "hello", "--who", "rod")[:2] == (0, "hello rod\n")


def test_python_dash_m_subprocess():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    p = subprocess.run([sys.executable, "-m", "tendoscope", "statics", "--robot", "paper-1tendon",
                        "--basis", "ky=2", "--tension", "1", "--json"],
                       capture_output=True, text=True, env=env, timeout=300, stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["tip_position"][2] > 0.02
    p = subprocess.run([sys.executable, "-m", "tendoscope", "statics", "--robot", "paper-1tendon",
                        "--basis", "ky=2", "--tension", "-1"],
                       capture_output=True, text=True, env=env, timeout=300, stdin=subprocess.DEVNULL)
    assert p.returncode == 2 and p.stderr.startswith("tendoscope: error: tension[0]: got ")
    assert "Traceback" not in p.stderr
