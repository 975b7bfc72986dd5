"""`tendoscope simulate` of a robot with hysteretic tendons carries the disks' friction states
(simulation/friction_dynamics.py: simulate_hysteretic)."""

import json

import numpy as np

from tendoscope.cli import main
from tendoscope.model.robotfile import dump_robot
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot

INPUT = "sine:amp=4,omega=16"   # pulled in over 0-0.196 s, let out over 0.196-0.393 s


def _sim(tmp_path, capsys, friction):
    rob = prototype_robot(friction=friction, presliding=PROTOTYPE_PRESLIDING if friction == "hysteretic" else 0.0)
    f = tmp_path / f"{friction}.toml"
    f.write_text(dump_robot(rob))
    assert main(["simulate", "--robot", str(f), "--basis", "ky=3,ex=1", "--duration", "0.4", "--input", INPUT,
                 "--gravity", ",".join(map(str, PROTOTYPE_GRAVITY)), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_hysteretic_follows_capstan_while_pulled_and_lags_when_let_out(tmp_path, capsys):
    """While the tendon is pulled in from rest every state stays +1 (the capstan state), so the
    trajectory is the capstan robot's, here from the other (stiff, adaptive) integrator; once
    let out the states turn to -1: the tension now rises toward the tip, and later in the
    letting out the rod stays more bent than with the capstan law."""
    h = _sim(tmp_path, capsys, "hysteretic")
    c = _sim(tmp_path, capsys, "capstan")
    assert h["integrator"] == "rk4+friction-states" and "friction_states" not in c
    t = np.array(h["t"])
    S = np.array(h["friction_states"])
    th, tc = np.array(h["tip_position"]), np.array(c["tip_position"])
    pull = t <= 0.19
    assert np.all(S[pull] == 1.0)
    assert np.abs(th[pull] - tc[pull]).max() < 2e-5                    # [m]
    assert np.all(np.array(h["final_friction_states"]) < -0.9)
    rest = th[0]
    bend_h = np.linalg.norm(th - rest, axis=1)
    bend_c = np.linalg.norm(tc - rest, axis=1)
    late = (t > 0.28) & (t < 0.36)   # the later part of the letting out (around the peak the
    # rod's own dynamics and the states' turn from +1 dominate: there it is 3 mm less bent)
    assert np.all(bend_h[late] > bend_c[late] + 2e-3)                  # measured: 3.5-9 mm more
