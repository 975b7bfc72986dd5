"""Output files (issue 9, item 1): only regular files or new paths, symlinks followed,
read-only files only with --force, distinct outputs, clean interrupts."""

import os
import signal
import subprocess
import sys
import time

import pytest

from tendoscope.cli import main
from tendoscope.errors import InputError
from tendoscope.fileio import atomic_write, atomic_write_text, check_output_file, forcing


def _one_error_line(capsys, field):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tendoscope: error: ") and field in err[0], err
    return err[0]


@pytest.mark.parametrize("target, kind", [("/dev/null", "character device"), ("dir", "directory"),
                                          ("fifo", "FIFO")])
def test_special_files_refused(tmp_path, target, kind):
    if target == "dir":
        target = str(tmp_path)
    elif target == "fifo":
        target = str(tmp_path / "f")
        os.mkfifo(target)
    with pytest.raises(InputError, match=kind):
        check_output_file(target, "out")
    with pytest.raises(InputError, match=kind):
        atomic_write_text(target, "x")
    assert not os.path.isfile(target)


def test_symlink_target_replaced_link_kept(tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to(tmp_path / "new-target.csv")
    atomic_write_text(dangling, "made")
    assert dangling.is_symlink() and (tmp_path / "new-target.csv").read_text() == "made"
    (tmp_path / "to-dev").symlink_to("/dev/null")
    with pytest.raises(InputError, match="symlink to /dev/null"):
        check_output_file(tmp_path / "to-dev", "out")


def test_read_only_needs_force(tmp_path):
    ro = tmp_path / "ro.csv"
    ro.write_text("keep")
    ro.chmod(0o444)
    with pytest.raises(InputError, match="read-only"):
        atomic_write_text(ro, "x")
    assert ro.read_text() == "keep"
    with forcing():
        atomic_write_text(ro, "forced")
    assert ro.read_text() == "forced" and (ro.stat().st_mode & 0o777) == 0o444


def test_interrupted_write_leaves_old_file_and_no_temp(tmp_path):
    f = tmp_path / "out.csv"
    f.write_text("earlier")

    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(f, write)
    assert f.read_text() == "earlier" and os.listdir(tmp_path) == ["out.csv"]


def test_cli_same_path_twice_and_input_as_output(tmp_path, capsys):
    x = str(tmp_path / "x")
    assert main(["estimate", "example", "--out", x, "--plot", x]) == 2
    _one_error_line(capsys, "plot")
    assert not os.path.exists(x)
    rec = tmp_path / "rec.csv"
    rec.write_text("t,y1,u1\n0,0,0\n")
    assert main(["estimate", str(rec), "--out", str(rec)]) == 2
    _one_error_line(capsys, "out")
    assert rec.read_text() == "t,y1,u1\n0,0,0\n"


@pytest.mark.parametrize("out", ["/dev/null", "/dev/stdout"])
def test_cli_refuses_devices(out, capsys):
    assert main(["simulate", "--robot", "paper-1tendon", "--basis", "ky=1", "--duration", "0.1",
                 "--plot", out]) == 2
    _one_error_line(capsys, "plot")


def test_cli_read_only_refused_without_force(tmp_path, capsys):
    ro = tmp_path / "ro.png"
    ro.write_text("keep")
    ro.chmod(0o444)
    argv = ["simulate", "--robot", "paper-1tendon", "--basis", "ky=1,ex=0", "--duration", "0.05",
            "--input", "constant:amp=1", "--plot", str(ro)]
    assert main(argv) == 2
    assert "--force" in _one_error_line(capsys, "plot")
    assert ro.read_text() == "keep"
    assert main(argv + ["--force"]) == 0
    assert ro.stat().st_size > 1000


def test_sigterm_one_line_exit_130_file_intact(tmp_path):
    png = tmp_path / "sim.png"
    png.write_text("earlier")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen(
        [sys.executable, "-m", "tendoscope", "simulate", "--robot", "paper-1tendon", "--basis", "ky=1,ex=0",
         "--duration", "1000", "--integrator", "rk4", "--dt", "1e-4", "--plot", str(png), "--progress"],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env)
    buf = b""
    deadline = time.monotonic() + 120
    while b"simulate [" not in buf and time.monotonic() < deadline:   # the run has started
        buf += os.read(proc.stderr.fileno(), 256)
    proc.send_signal(signal.SIGTERM)
    rest = proc.stderr.read()
    rc = proc.wait(timeout=60)
    lines = [ln for ln in (buf + rest).decode().replace("\r", "\n").splitlines() if ln.strip()]
    assert rc == 130 and lines[-1] == "tendoscope: interrupted"
    assert not any("Traceback" in ln for ln in lines)
    assert png.read_text() == "earlier" and os.listdir(tmp_path) == ["sim.png"]
