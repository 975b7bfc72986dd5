"""CLI estimate / identify: bad input exits 2 with one line naming the field, output paths
are checked before the long run, results are printed before files are written, and
`estimate example` uses the identified robot by default."""

import json
import os

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.experiment import evaluation as estimation
from tendoscope.experiment import identify
from tendoscope.experiment.synthetic import example_path

REC = "t,y1,u1,tip_x,tip_y,tip_z\n" + "".join(
    f"{k * 0.01:.2f},-0.00001,-0.2" + (",0.2499,0.0,-0.003\n" if k % 2 == 0 else "\n") for k in range(20))
WEIGHTS = ("# markers: 0.125, 0.1875, 0.25\nmass_kg,m1_x,m1_z,m2_x,m2_z,m3_x,m3_z\n"
           "0,0.1249,-0.005,0.187,-0.012,0.249,-0.02\n0.01,0.1248,-0.008,0.186,-0.02,0.247,-0.035\n")


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working directory with a small recording, identification data, a file NOFILE (not
    a directory) and a directory adir; the long runs fail the test if they are reached."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rec.csv").write_text(REC)
    (tmp_path / "w.csv").write_text(WEIGHTS)
    (tmp_path / "NOFILE").write_text("a file, not a directory")
    (tmp_path / "adir").mkdir()
    (tmp_path / "nocols.csv").write_text("t,y1\n0,0\n0.01,0\n")
    (tmp_path / "nomass.csv").write_text(WEIGHTS.replace("mass_kg", "weight"))
    return tmp_path


def no_long_runs(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the long run started before the inputs were checked")

    monkeypatch.setattr(estimation, "estimate_recording", boom)
    monkeypatch.setattr(identify, "identify", boom)


def one_line_error(capsys, field):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tendoscope: error: "), err
    assert field in err[0], (field, err[0])
    return err[0]


@pytest.mark.parametrize("argv, field", [
    (["estimate", "missing.csv"], "recording"),
    (["estimate", "nocols.csv"], "column u1"),
    (["estimate", "rec.csv", "--out", "NOFILE/x.csv"], "out"),
    (["estimate", "rec.csv", "--out", "nodir/x.csv"], "out"),
    (["estimate", "rec.csv", "--out", "adir"], "out"),
    (["estimate", "rec.csv", "--plot", "NOFILE/x.png"], "plot"),
    (["estimate", "example", "--plot", "NOFILE/x.png"], "plot"),
    (["estimate", "rec.csv", "--basis", "ky=x"], "basis.ky"),
    (["estimate", "rec.csv", "--basis", "qq=1"], "basis"),
    (["estimate", "rec.csv", "--robot", "nosuchrobot"], "robot"),
    (["identify", "--weights", "missing.csv"], "static tests"),
    (["identify", "--weights", "nomass.csv"], "mass_kg"),
    (["identify", "--weights", "w.csv", "--out", "NOFILE/r.toml"], "out"),
    (["identify", "example", "--out", "nodir/r.toml"], "out"),
    (["identify", "--weights", "w.csv", "--basis", "ky=x"], "basis.ky"),
    (["identify", "--weights", "w.csv", "--dynamic-basis", "ky=-3"], "dynamic-basis"),
    (["identify", "--weights", "w.csv", "--initial", "E=-1"], "initial.E"),
    (["identify", "somerun"], "RUN"),
    (["identify"], "identify"),
])
def test_bad_inputs_exit_2_with_one_line(work, monkeypatch, capsys, argv, field):
    no_long_runs(monkeypatch)
    assert main(argv + ["--no-progress"]) == 2
    one_line_error(capsys, field)
    assert sorted(os.listdir(work)) == ["NOFILE", "adir", "nocols.csv", "nomass.csv", "rec.csv", "w.csv"]


def test_report_is_printed_before_the_files_are_written(work, monkeypatch, capsys):
    def disk_full(*a, **k):
        raise OSError(28, "No space left on device", "est.csv")

    monkeypatch.setattr(estimation, "write_estimates", disk_full)
    assert main(["estimate", "rec.csv", "--basis", "ky=1,ex=0", "--out", "est.csv", "--no-progress"]) == 2
    out = capsys.readouterr()
    assert "tip error vs ground truth" in out.out and "real-time ratio" in out.out
    err = out.err.strip().splitlines()
    assert len(err) == 1 and "est.csv" in err[0] and "No space" in err[0]


def test_estimate_writes_into_an_existing_directory(work, capsys):
    assert main(["estimate", "rec.csv", "--basis", "ky=1,ex=0", "--out", "adir/est.csv", "--json",
                 "--no-progress"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["out"] == "adir/est.csv" and (work / "adir" / "est.csv").read_text().startswith("# tendoscope")
    assert d["robot"] == "prototype" and d["robot_file"] is None


def test_estimate_example_defaults_to_the_identified_robot(monkeypatch, capsys):
    seen = {}

    def capture(rec, robot, *a, **kw):   # the CLI hands the robot on (estimation.setup builds the model)
        seen["robot"] = robot
        raise SystemExit(0)

    from tendoscope.experiment import streamed

    monkeypatch.setattr(estimation, "estimate_recording", capture)
    monkeypatch.setattr(streamed, "estimate_file", capture)   # the CSV read block by block (no --plot)
    with pytest.raises(SystemExit):
        main(["estimate", "example", "--no-progress"])
    robot = seen["robot"]
    assert robot.name == "prototype-identified"
    from tendoscope.model.robotfile import load_robot

    assert robot == load_robot(example_path("identified"))
    with pytest.raises(SystemExit):
        main(["estimate", "example", "--robot", "prototype", "--no-progress"])
    assert seen["robot"].name == "prototype"
    # --help says so
    assert main(["estimate", "--help"]) == 0
    assert "prototype-identified.toml" in " ".join(capsys.readouterr().out.split())


def test_shipped_identified_robot_is_the_identification_of_the_shipped_data():
    """data/prototype-identified.toml: the prototype's geometry with E, rho, mu, eta as
    `tendoscope identify example` finds them (close to, but not, the true values)."""
    from tendoscope.experiment.identify import with_parameters
    from tendoscope.model.robotfile import load_robot
    from tendoscope.setups.prototype import prototype_robot

    r = load_robot(example_path("identified"))
    with open(example_path("truth"), encoding="utf-8") as fh:
        true = json.load(fh)["true_parameters"]
    fitted = {"E": r.rod.E, "rho": r.rod.rho, "eta": r.rod.eta, "mu": r.tendons[0].mu}
    for k, tv in (("E", true["E_Pa"]), ("rho", true["rho_kg_m3"]), ("eta", true["eta_Pa_s"])):
        assert fitted[k] != tv and abs(fitted[k] / tv - 1) < 0.02, (k, fitted[k], tv)
    # mu: the data come from the independent PyElastica plant (disk-guided tendon, native law),
    # which the GVS polynomial model fitting it cannot follow exactly (curvature jumps at the
    # disks, stretch-dependent section): the fitted friction absorbs that mismatch (0.15 for
    # a true 0.1 on the shipped data), so only its order of magnitude is checked
    assert 0.5 < fitted["mu"] / true["mu"][0] < 2.0, ("mu", fitted["mu"], true["mu"][0])
    assert r == with_parameters(prototype_robot(), **fitted).replace(name="prototype-identified")
    text = open(example_path("identified"), encoding="utf-8").read()
    assert "stiffness and density" in text and "damping" in text
    assert np.isfinite(r.rod.E)
