"""Robot description files: round trips, the example file, and errors naming the key path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.model.robot import (
    DiskTendon,
    FunctionRouting,
    LinearRouting,
    RadialRouting,
    RadiusFunction,
    RadiusTable,
    Robot,
    Rod,
    Taper,
    Tendon,
)
from tendoscope.model.robotfile import (
    dump_robot,
    load_robot,
    loads_robot,
    save_robot,
)
from tendoscope.setups import PRESETS, preset, resolve_robot

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "paper-3tendon.toml"

BASE = """\
[robot]
name = "t"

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
kind = "radial"
angle_deg = 90.0

[[tendon]]
kind = "radial"
angle_deg = 210.0
"""


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_round_trip(name, tmp_path):
    robot = preset(name)
    assert loads_robot(dump_robot(robot)) == robot
    path = tmp_path / f"{name}.toml"
    save_robot(robot, path)
    assert load_robot(path) == robot
    assert resolve_robot(str(path)) == robot


def test_round_trip_every_kind():
    rod = Rod(L=0.3, radius=RadiusTable((0.0, 0.1, 0.3), (0.01, 0.008, 0.004)), E=1.5e6, nu=0.45,
              rho=1000.0)
    tendons = (
        Tendon(RadialRouting(45.0, 0.8), X_start=0.05, X_end=0.2, name='a "quoted" \\ name'),
        Tendon(LinearRouting(0.0, 0.009, 0.002, 0.003), name="lin\u00e9aire"),
        DiskTendon((0.1, 0.2, 0.3), ((0.0, 0.02), (0.01, 0.02), (0.0, 0.015)), mu=0.1,
                   base_offset=(0.0, 0.025), name="disks"),
        DiskTendon((0.15,), ((0.0, -0.02),)),
    )
    robot = Robot(rod, tendons, name="every kind")
    assert loads_robot(dump_robot(robot)) == robot


def test_example_file_is_the_preset():
    assert load_robot(EXAMPLE) == preset("paper-3tendon")


def test_defaults_and_name_from_file(tmp_path):
    path = tmp_path / "my-bot.toml"
    path.write_text(BASE.replace('[robot]\nname = "t"\n', ""))
    robot = load_robot(path)
    assert robot.name == "my-bot"
    assert robot.rod.eta == 0.0
    assert robot.tendons[0] == Tendon(RadialRouting(90.0, 1.0))
    assert robot.n_tendons == 2


def test_callables_cannot_be_dumped():
    fn_rod = Rod(L=0.25, radius=RadiusFunction(lambda X: 0.01 + 0 * X, lambda X: 0 * X), E=2e6,
                 nu=0.5, rho=1000.0)
    with pytest.raises(InputError, match="cannot be written") as e:
        dump_robot(Robot(fn_rod, ()))
    assert e.value.field == "rod.radius"
    zero = np.zeros_like
    routing = FunctionRouting(lambda X: (zero(X), 0.002 + zero(X), zero(X), zero(X)))
    robot = Robot(preset("paper-1tendon").rod, (Tendon(RadialRouting(0.0)), Tendon(routing)))
    with pytest.raises(InputError, match="cannot be written") as e:
        dump_robot(robot)
    assert e.value.field.startswith("tendons[1]")


@pytest.mark.parametrize("edit, field, expected", [
    (lambda s: s + "\n[extra]\na = 1\n", "extra", "no such key"),
    (lambda s: s.replace("rho = 1121.0", "rho = 1121.0\nLx = 1.0"), "rod.Lx", "no such key"),
    (lambda s: s.replace("E = 2.0e6\n", ""), "rod.E", "required"),
    (lambda s: s.replace("E = 2.0e6", 'E = "2e6"'), "rod.E", "a number [Pa]"),
    (lambda s: s.replace("L = 0.25", "L = nan"), "rod.L", "finite"),
    (lambda s: s.replace("L = 0.25", "L = -0.25"), "rod.L", "> 0"),
    (lambda s: s.replace("nu = 0.5", "nu = 0.7"), "rod.nu", "Poisson"),
    (lambda s: s.replace('kind = "taper"', 'kind = "cone"'), "rod.radius.kind", '"taper"'),
    (lambda s: s.replace("r_tip = 0.003", "r_tip = true"), "rod.radius.r_tip", "a number"),
    (lambda s: s.replace('kind = "taper"\nr_base = 0.0125\nr_tip = 0.003',
                         'kind = "table"\nX = [0.0, 0.2]\nr = [0.01, 0.005]'),
     "rod.radius.X", "from 0 to L"),
    (lambda s: s.replace("angle_deg = 210.0", 'angle_deg = "210"'), "tendon[1].angle_deg", "a number [deg]"),
    (lambda s: s.replace("angle_deg = 90.0", "angle = 90.0"), "tendon[0].angle", "no such key"),
    (lambda s: s.replace("angle_deg = 90.0\n", ""), "tendon[0].angle_deg", "required"),
    (lambda s: s.replace("angle_deg = 90.0", "angle_deg = 90.0\nfraction = 1.5"), "tendon[0].fraction",
     "inside the cross-section"),
    (lambda s: s.replace("angle_deg = 90.0", "angle_deg = 90.0\nX_end = 0.3"), "tendon[0].X_end", "X_end <= L"),
    (lambda s: s.replace('kind = "radial"\nangle_deg = 90.0', 'kind = "spiral"'), "tendon[0].kind", '"radial"'),
    (lambda s: s.replace('kind = "radial"\nangle_deg = 90.0',
                         'kind = "linear"\ny0 = 0.0\nz0 = 0.02\ny1 = 0.0\nz1 = 0.0'),
     "tendon[0]", "inside the cross-section"),
    (lambda s: s + '\n[[tendon]]\nkind = "disks"\nX = [0.1, 0.2]\noffsets = [[0.0, 0.02]]\n',
     "tendon[2].offsets", "one [y, z] pair per disk"),
    (lambda s: s + '\n[[tendon]]\nkind = "disks"\nX = [0.2, 0.1]\noffsets = [[0.0, 0.02], [0.0, 0.02]]\n',
     "tendon[2].X", "increasing"),
    (lambda s: s + '\n[[tendon]]\nkind = "disks"\nX = [0.1]\noffsets = [[0.0, 0.02, 0.0]]\n',
     "tendon[2].offsets[0]", "a pair"),
    (lambda s: s + '\n[[tendon]]\nkind = "disks"\nX = [0.1]\noffsets = [[0.0, 0.02]]\nmu = -1\n',
     "tendon[2].mu", ">= 0"),
    (lambda s: s[:s.rindex("[[tendon]]")].replace("[[tendon]]", "[tendon]"), "tendon", "[[tendon]]"),
    (lambda s: s.replace('name = "t"', "name = 3"), "robot.name", "a string"),
])
def test_errors_name_file_and_key(tmp_path, edit, field, expected):
    path = tmp_path / "bad.toml"
    path.write_text(edit(BASE))
    with pytest.raises(InputError) as e:
        load_robot(path)
    assert e.value.field == f"{path}: {field}"
    assert expected in e.value.expected


def test_syntax_error_names_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[rod\nL = 1\n")
    with pytest.raises(InputError, match="valid TOML") as e:
        load_robot(path)
    assert e.value.field == str(path)


def test_resolve_robot():
    assert resolve_robot("paper-1tendon") == preset("paper-1tendon")
    assert resolve_robot(EXAMPLE) == preset("paper-3tendon")
    for bad in ("paper-7tendon", "missing.toml"):
        with pytest.raises(InputError) as e:
            resolve_robot(bad)
        assert e.value.field == "robot" and "paper-1tendon" in e.value.expected


def test_dump_is_documented_toml():
    text = dump_robot(preset("paper-3tendon"))
    assert "[rod.radius]" in text and text.count("[[tendon]]") == 3
    assert "# length [m]" in text and "Pa*s" in text
    assert Taper(0.0125, 0.003) == loads_robot(text).rod.radius
