"""Held-out PyElastica plant runs for issue 19 (load estimation that generalises, no harm).

    PYTHONPATH=src python benchmarks/heldout_runs.py DIR [--runs NAME,...] [--check]

Writes, for each run ``NAME``, ``DIR/NAME.csv`` (recording, the format of ``tendoscope
estimate``), ``DIR/NAME_robot.toml`` (the robot, exactly as simulated) and
``DIR/NAME_truth.json`` (noise-free tip and markers at the mocap times, the true tip force,
the settings), each atomically. ``DIR`` must exist; nothing is written into the repository.
These runs are deliberately different from the tuning data (tests/data/plant/*.csv and the
shipped example) in input, load and robot:

``three_rotload``  :func:`heldout_three_tendon_robot` (``paper-3tendon``, continuous tendons,
    with eta = 2000 Pa s), three independent random pulls (``RandomPull`` seeds 11-13,
    0.2-3.5 N), and a tip force :func:`rotating_force`: a lateral 0.1-0.3 N force turning
    slowly about the rest axis plus an axial -0.12 N component, on over [1, 2.8) s and
    [3.8, 6) s, off otherwise. 6 s.
``three_noload``   the same robot and input, no load (the pair measures harm).
``one_random``     :func:`heldout_one_tendon_robot` (L = 0.20 m, E = 3.2 MPa, taper 10 -> 3.5
    mm, eta = 2.5 kPa s, 8 disks, holes 3.5 mm outside the surface, mu = 0.06), a random
    pull 0.2-5 N (seed 21), no load. 7 s.
``one_load``       the same with a tip force (0.05, 0.03, -0.12) N scaled by 1 + 0.3 sin(1.3 t),
    on over [2, 5) s. 7 s.

Plant: :class:`tendoscope.plant.ElasticaPlant` (native law), :data:`ELEMENTS` = 16 elements
(the shipped fixtures' 40 elements cost hours per run on a shared machine: the explicit step
limit scales with the element length squared; at 16-20 elements the plant's tip is a few mm
at most off its converged tip, docs/plant.md and ``--check``: a plant discretisation error
of that size is part of the mismatch the observers see), gravity -z, from rest at the
unloaded static equilibrium under the first tension
(:func:`tendoscope.plant.recordings.start_up`). Sensors as :func:`tendoscope.plant.record`:
actuators at 100 Hz (quantised encoder, 0.01 N load-cell noise), mocap at 90 Hz (tip and
markers at L/2, 3L/4, 0.3 mm noise), noise seed 0; tension linear between the 900 Hz
base-clock ticks, the tip force constant over each tick (its value at the tick's start). The
recording's ``Fext_*`` columns hold the true force at the mocap times.

``--check``: the independent check of the generator, per run: the plant relaxed under held
tensions (3 N on tendon 1, 2 N on the others) and the run's tip force at its first switch-on,
at the run's element length ``h`` and at ``h / 2``, against tendoscope's GVS statics with the
same load (``solve_statics``, basis ``CHECK_BASIS``); prints the tip distances [mm] and writes
``DIR/check_<runs>.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

GRAVITY = (0.0, 0.0, -9.81)
ELEMENTS = 16
"""Plant elements over the rod (the disks and markers fall on element boundaries; module
docstring)."""
MARKER_FRACTIONS = (0.5, 0.75, 1.0)
CHECK_BASIS = "tx=3,ky=5,kz=5,ex=3,sy=1,sz=1"
"""GVS basis of the ``--check`` statics (rich, with torsion and shear: a lateral tip force twists
the rod; without torsion the one-tendon check was 4 mm off, with it 0.3 mm from a basis of
lower degrees, so its own truncation error is well below 1 mm)."""


def heldout_one_tendon_robot():
    """A one-tendon disk-guided robot unlike the shipped ones (our choice, plausible silicone
    values): L = 0.20 m, E = 3.2 MPa, nu = 0.5, rho = 1150 kg/m^3, eta = 2500 Pa s, taper
    r = 10 -> 3.5 mm, 8 disks 25 mm apart with the holes 3.5 mm outside the surface on +z,
    capstan friction mu = 0.06."""
    from tendoscope.model.robot import Rod, Taper
    from tendoscope.setups.prototype import prototype_robot

    rod = Rod(L=0.20, radius=Taper(0.010, 0.0035), E=3.2e6, nu=0.5, rho=1150.0, eta=2500.0,
              law="incompressible")
    return prototype_robot(n_disks=8, hole_clearance=0.0035, mu=0.06, rod=rod).replace(name="heldout-1tendon")


def rotating_force(t: float) -> np.ndarray:
    """Tip force [N, spatial] of ``three_rotload`` while on: lateral magnitude
    ``0.2 + 0.1 sin(0.9 t)`` at the angle ``0.5 + 0.7 t`` rad about +x (from +y toward +z),
    axial ``-0.12`` N."""
    a = 0.5 + 0.7 * t
    m = 0.2 + 0.1 * math.sin(0.9 * t)
    return np.array([-0.12, m * math.cos(a), m * math.sin(a)])


def one_force(t: float) -> np.ndarray:
    """Tip force [N, spatial] of ``one_load`` while on."""
    return (1.0 + 0.3 * math.sin(1.3 * t)) * np.array([0.05, 0.03, -0.12])


@dataclass(frozen=True)
class Run:
    robot: str            # "three" (heldout_three_tendon_robot) or "one" (heldout_one_tendon_robot)
    duration: float
    seeds: tuple          # RandomPull seed per tendon
    T_range: tuple        # (T_min, T_max) [N]
    T_start: tuple        # per tendon [N]
    force: object = None  # t -> (3,) [N] while on, or None
    windows: tuple = ()   # ((t_on, t_off), ...) [s]
    note: str = ""


RUNS = {
    "three_rotload": Run("three", 6.0, (11, 12, 13), (0.2, 3.5), (1.0, 1.5, 0.5), rotating_force,
                         ((1.0, 2.8), (3.8, 6.0)), "rotating lateral 0.1-0.3 N + axial -0.12 N tip force"),
    "three_noload": Run("three", 6.0, (11, 12, 13), (0.2, 3.5), (1.0, 1.5, 0.5), None, (),
                        "three_rotload's robot and input, no load"),
    "one_random": Run("one", 7.0, (21,), (0.2, 5.0), (1.0,), None, (), "random pull, no load"),
    "one_load": Run("one", 7.0, (21,), (0.2, 5.0), (1.0,), one_force, ((2.0, 5.0),),
                    "one_random with a tip force (0.05, 0.03, -0.12) N x (1 + 0.3 sin 1.3 t)"),
}


def heldout_three_tendon_robot():
    """``paper-3tendon`` (continuous tendons) with the Kelvin-Voigt damping eta = 2000 Pa s
    instead of 5000 (our choice: the explicit plant's step limit scales with 1/eta, so the
    three-tendon run costs 2.5 times less; a softer-damped silicone, still within the
    shipped robots' 3300-5000 Pa s order)."""
    from tendoscope.setups import preset

    r = preset("paper-3tendon")
    return r.replace(rod=dataclasses.replace(r.rod, eta=2000.0), name="paper-3tendon-eta2000")


def robot_of(run: Run):
    return heldout_three_tendon_robot() if run.robot == "three" else heldout_one_tendon_robot()


def element_length(robot) -> float:
    """[m] plant element length of ``robot``'s runs: ``L / ELEMENTS``."""
    return robot.rod.L / ELEMENTS


def inputs_of(run: Run):
    """``u_fun(t) -> u_a`` [N] (``-T``) of ``run``: one ``RandomPull`` per tendon."""
    from tendoscope.experiment.synthetic import RandomPull

    pulls = [RandomPull(seed=s, duration=run.duration, T_min=run.T_range[0], T_max=run.T_range[1], T_start=T0)
             for s, T0 in zip(run.seeds, run.T_start, strict=True)]
    return lambda t: np.array([-p.tension(t) for p in pulls])


def force_at(run: Run, t: float) -> np.ndarray:
    if run.force is None or not any(a <= t + 1e-12 < b for a, b in run.windows):
        return np.zeros(3)
    return np.asarray(run.force(t), dtype=float)


def simulate(name: str, run: Run, progress=None):
    """``(Recording, truth dict, robot)`` of ``run`` (module docstring)."""
    from tendoscope.experiment.recording import Recording
    from tendoscope.experiment.sensors import Sensors
    from tendoscope.plant.recordings import start_up
    from tendoscope.plant.rod import ElasticaPlant

    robot = robot_of(run)
    L = robot.rod.L
    u_fun = inputs_of(run)
    mX = tuple(f * L for f in MARKER_FRACTIONS)
    plant = ElasticaPlant(robot, element_length=element_length(robot), gravity=GRAVITY, extra_points=mX)
    k_tip = plant.node_index(L)
    F0 = plant.Fext[:, k_tip].copy()
    s = Sensors()
    fa, fm = int(s.actuator_rate), int(s.mocap_rate)
    base = math.lcm(fa, fm)
    ka, km = base // fa, base // fm
    nb = int(round(run.duration * base))

    def tension(t):
        return np.maximum(-u_fun(t), 0.0)

    w0 = time.perf_counter()
    start_up(plant, tension(0.0))
    plant.t = 0.0
    ta, y, u, tm, pos, fx = [], [], [], [], [], []
    for i in range(nb + 1):
        t = i / base
        F = force_at(run, t)
        plant.Fext[:, k_tip] = F0 + F
        if i % ka == 0:
            ta.append(t)
            y.append(plant.y_a())
            u.append(u_fun(t))
        if i % km == 0:
            tm.append(t)
            pos.append([plant.point(X) for X in mX])
            fx.append(F)
        if i < nb:
            plant.advance(1.0 / base, tension(t), tension((i + 1) / base))
        if progress is not None and i % (base // 2) == 0:
            progress(name, t, time.perf_counter() - w0)
    wall = time.perf_counter() - w0
    ta, y, u, tm, pos, fx = map(np.array, (ta, y, u, tm, pos, fx))
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(pos))):
        raise RuntimeError(f"{name}: non-finite plant state")
    rng = np.random.default_rng(0)
    rec = Recording(t=ta, y_a=s.length(y), u_a=s.force(u, rng), mocap_t=tm, tip=s.position(pos[:, -1], rng),
                    marker_X=mX[:-1], markers=s.position(pos[:, :-1], rng),
                    fext=fx if run.force is not None else None,
                    metadata={"robot": robot.name, "gravity": ", ".join(f"{g:g}" for g in GRAVITY),
                              "source": (f"tendoscope.plant (PyElastica Cosserat rod, {plant.n} elements, law native, "
                                         f"dt {plant.dt:.3g} s), held-out run {name} (benchmarks/heldout_runs.py)"),
                              "sensors": (f"encoder {s.encoder_counts} counts/rev on r = {s.pulley_radius * 1e3:g} mm; "
                                          f"load cell noise {s.force_noise:g} N; mocap {fm:g} Hz, noise "
                                          f"{s.mocap_noise * 1e3:g} mm")})
    truth = {"run": name, "robot": robot.name, "gravity_m_s2": list(GRAVITY), "duration_s": run.duration,
             "law": "native", "n_elements": plant.n, "dt_s": plant.dt, "wall_time_s": wall,
             "input": f"RandomPull per tendon: seeds {list(run.seeds)}, T {list(run.T_range)} N, "
                      f"T_start {list(run.T_start)} N",
             "load": run.note, "load_windows_s": [list(w) for w in run.windows],
             "t_act": np.round(ta, 6).tolist(), "tension_N": np.round(-u, 6).tolist(),
             "t_mocap": np.round(tm, 6).tolist(), "tip_m": np.round(pos[:, -1], 7).tolist(),
             "markers_m": np.round(pos, 7).tolist(), "fext_N": np.round(fx, 7).tolist()}
    return rec, truth, robot


def write(directory: Path, name: str, rec, truth: dict, robot) -> None:
    from tendoscope.experiment.recording import save_recording
    from tendoscope.fileio import atomic_write_text
    from tendoscope.model.robotfile import dump_robot

    save_recording(directory / f"{name}.csv", rec, t_decimals=5, y_decimals=7, force_decimals=3,
                   position_decimals=5)
    atomic_write_text(directory / f"{name}_robot.toml", dump_robot(robot))
    atomic_write_text(directory / f"{name}_truth.json", json.dumps(truth) + "\n")


def check(run_name: str, T, F) -> dict:
    """Tip of the plant relaxed under tensions ``T`` [N] and tip force ``F`` [N] against the
    GVS statics (``CHECK_BASIS``) with the same load; distances [m]."""
    from tendoscope.model.gvs import GVSModel, Loads, PointLoad
    from tendoscope.plant.rod import ElasticaPlant
    from tendoscope.simulation.statics import solve_statics

    run = RUNS[run_name]
    robot = robot_of(run)
    L = robot.rod.L
    T, F = np.asarray(T, float), np.asarray(F, float)
    res = {"run": run_name, "T_N": T.tolist(), "F_N": F.tolist()}
    for n in (1, 2):
        plant = ElasticaPlant(robot, element_length=element_length(robot) / n, gravity=GRAVITY, point_loads=((L, F, (0, 0, 0)),))
        plant.relax(T)
        res[f"plant_h{n}_tip_m"] = plant.tip().tolist()
    model = GVSModel(robot, CHECK_BASIS, Loads(GRAVITY, (PointLoad(L, tuple(F)),)))
    st = solve_statics(model, -T, raise_on_fail=True)
    gvs = np.asarray(model.tip(st.q)[0], float)
    res["gvs_tip_m"] = gvs.tolist()
    for n in (1, 2):
        res[f"dist_gvs_plant_h{n}_mm"] = 1e3 * float(np.linalg.norm(gvs - np.array(res[f"plant_h{n}_tip_m"])))
    res["tip_deflection_mm"] = 1e3 * float(np.linalg.norm(gvs - np.array([L, 0.0, 0.0])))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="existing output directory (outside the repository)")
    ap.add_argument("--runs", default=",".join(RUNS), help=f"comma-separated subset of {', '.join(RUNS)}")
    ap.add_argument("--check", action="store_true", help="run the GVS-vs-plant statics check instead")
    a = ap.parse_args(argv)
    d = Path(a.dir)
    if not d.is_dir():
        raise SystemExit(f"heldout_runs: {d} is not an existing directory")
    names = [n for n in a.runs.split(",") if n]
    bad = [n for n in names if n not in RUNS]
    if bad:
        raise SystemExit(f"heldout_runs: unknown run(s) {bad}; known: {', '.join(RUNS)}")
    if a.check:
        from tendoscope.fileio import atomic_write_text

        out = []
        for n in names:
            run = RUNS[n]
            T = np.full(len(run.seeds), 2.0)
            T[0] = 3.0
            F = np.asarray(run.force(run.windows[0][0]), float) if run.force is not None else np.zeros(3)
            r = check(n, T, F)
            out.append(r)
            print(json.dumps({k: v for k, v in r.items() if not k.endswith("tip_m")}), flush=True)
        atomic_write_text(d / f"check_{'_'.join(names)}.json", json.dumps(out, indent=1) + "\n")
        return 0

    def progress(name, t, wall):
        print(f"{name}: t = {t:.1f} s simulated, {wall:.0f} s wall", file=sys.stderr, flush=True)

    for n in names:
        rec, truth, robot = simulate(n, RUNS[n], progress)
        write(d, n, rec, truth, robot)
        tip = np.array(truth["tip_m"])
        print(f"{n}: wall {truth['wall_time_s']:.0f} s, {truth['n_elements']} elements; tip x "
              f"{tip[:, 0].min():.4f}..{tip[:, 0].max():.4f}, y {tip[:, 1].min():.4f}..{tip[:, 1].max():.4f}, "
              f"z {tip[:, 2].min():.4f}..{tip[:, 2].max():.4f} m", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
