"""CLI simulate / observability / reproduce: results and one-line errors with exit 2."""

import json

import pytest

from tendoscope.cli import main


def test_simulate_json_and_plot(tmp_path, capsys):
    png = tmp_path / "sim.png"
    rc = main(["simulate", "--robot", "paper-1tendon", "--basis", "ky=1,ex=0", "--duration", "0.3",
               "--input", "constant:amp=1", "--json", "--plot", str(png)])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["success"] and png.stat().st_size > 1000
    assert len(d["t"]) == len(d["tip_position"]) == 31
    assert d["tip_position"][-1][2] > 0.0  # tendon 1 on +z lifts the tip
    assert d["tendon_length_change"][-1][0] < 0.0


def test_observability_verdicts(capsys):
    assert main(["observability", "--robot", "paper-1tendon", "--basis", "ky=1,ex=0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["observable_everywhere"] and d["detectable_everywhere"]
    # out-of-plane bending with one in-plane tendon: unobservable; with alpha 5 undetectable
    assert main(["observability", "--robot", "paper-1tendon", "--basis", "ky=0,kz=0", "--alpha", "5", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert not d["observable_everywhere"] and not d["detectable_everywhere"]


@pytest.mark.parametrize("argv, field", [
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "-1"], "duration"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "nan"], "duration"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--rtol", "0"], "rtol"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--input", "circle"], "input"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--input", "sine:amp=-2"], "amplitude"),
    (["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "1", "--plot", "NOFILE/x.png"], "plot"),
    (["observability", "--robot", "paper-1tendon", "--basis", "ky=1", "--alpha", "-1"], "alpha"),
    (["reproduce", "fig2a", "--plot", "NOFILE/x.png"], "plot"),
])
def test_bad_inputs_one_line_exit_2(argv, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "NOFILE").write_text("a file, not a directory")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tendoscope: error: ") and field in err[0]
