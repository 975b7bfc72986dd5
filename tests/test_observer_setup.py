"""The one road to an observer (tendoscope.estimation.setup): ObserverSettings validation
(one-line InputErrors naming the field), build_observer's defaults taken from
tendoscope.setups.observers, and a run-time POD basis ('pod:dof=N') reaching an estimate
from Python through estimate_recording -- the same numbers as the hand-built model of the
same basis, and an estimate near an independent static equilibrium of a finer plant."""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation import registry
from tendoscope.estimation.registry import register
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.estimation.setup import ObserverSettings, build_observer, observer_model
from tendoscope.experiment.evaluation import estimate_recording
from tendoscope.experiment.recording import Recording
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import observers, preset
from tendoscope.simulation.basis_fit import resolve_basis
from tendoscope.simulation.statics import solve_statics

ROBOT = preset("paper-1tendon")
G = (0.0, 0.0, -9.81)


@pytest.mark.parametrize("kw, field", [
    ({"estimator": "nope"}, "estimator"),
    ({"basis": "qq=2"}, "basis"),
    ({"basis": ""}, "basis"),
    ({"Q": -1.0}, "Q"),
    ({"R": [0.1, float("nan")]}, "R"),
    ({"alpha": float("inf")}, "alpha"),
    ({"alpha": -1.0}, "alpha"),
    ({"substeps": 0}, "substeps"),
    ({"n_gauss": 2.5}, "n_gauss"),
    ({"x0": "bent"}, "x0"),
    ({"x0": [0.0, float("nan")]}, "x0"),
    ({"load_noise": 1.0}, "load_noise"),
    ({"load_points": [-0.1]}, "load_points"),
    ({"sensors": ("sonar",)}, "sensors"),   # imu and base-wrench are sensors since issue 21
    ({"sensors": ()}, "sensors"),
    ({"estimator": "ekf", "Q": 10.0}, "Q"),
    ({"estimator": "ukf", "substeps": 2}, "substeps"),
    ({"estimator": "sdre", "process_noise": 1e-3}, "process_noise"),
])
def test_settings_errors_are_one_line_and_name_the_field(kw, field):
    with pytest.raises(InputError) as e:
        ObserverSettings(**kw)
    assert e.value.field.startswith(field)
    assert "\n" not in str(e.value)


def test_unknown_option_is_an_error():
    with pytest.raises(InputError) as e:
        ObserverSettings.from_options(Qdiag=3.0)
    assert e.value.field == "Qdiag"


def test_settings_are_normalised_and_frozen():
    s = ObserverSettings(Q=[1, 2], load_points=0.2, sensors="tendons")
    assert s.Q == (1.0, 2.0) and s.load_points == (0.2,) and s.sensors == ("tendons",)
    with pytest.raises(AttributeError):
        s.Q = 3.0
    assert s.replace(alpha=2.0).alpha == 2.0


def test_defaults_come_from_setups():
    obs = build_observer(ROBOT, ObserverSettings(basis="ky=1"), G)
    est = obs.estimator
    assert isinstance(est, SDREObserver)
    n2, na = 2 * obs.model.n, obs.model.n_a
    assert np.allclose(est.Q, observers.SDRE_Q * np.eye(n2))
    assert np.allclose(est.R, observers.SDRE_R * np.eye(na))
    assert est.alpha == observers.SDRE_ALPHA
    assert obs.record == {"Q": observers.SDRE_Q, "R": observers.SDRE_R, "alpha": observers.SDRE_ALPHA,
                          "substeps": observers.SDRE_SUBSTEPS, "x0": observers.DEFAULT_X0}
    assert tuple(obs.model.loads.gravity) == G
    # no gravity given: the set-ups' default
    assert tuple(observer_model(ROBOT, ObserverSettings(basis="ky=1")).loads.gravity) == \
        tuple(observers.DEFAULT_GRAVITY)


def test_a_given_model_takes_no_model_settings():
    m = GVSModel(ROBOT, "ky=1", Loads(gravity=G))
    with pytest.raises(InputError) as e:
        build_observer(ROBOT, ObserverSettings(basis="ky=2"), model=m)
    assert e.value.field == "basis"
    with pytest.raises(InputError) as e:
        build_observer(ROBOT, ObserverSettings(x0="statics"), model=m)   # needs u_a0
    assert e.value.field == "x0"
    x = build_observer(None, ObserverSettings(x0="statics"), model=m, u_a0=np.array([-1.0]))
    assert np.allclose(x.estimator.x[:m.n], solve_statics(m, np.array([-1.0])).q)


def test_a_registered_estimator_is_reachable_by_name():
    seen = {}

    def factory(model, x0, **options):
        seen.update(options)
        return SDREObserver(model, x0=x0)

    register("toy-sdre", factory, options=("Q", "R", "alpha", "substeps", "gain"))
    try:
        s = ObserverSettings(estimator="toy-sdre", basis="ky=1", Q=3.0)
        obs = build_observer(ROBOT, s, G)
        assert isinstance(obs.estimator, SDREObserver) and seen["Q"] == 3.0
        assert obs.record["estimator"] == "toy-sdre"
    finally:
        registry.ESTIMATORS.pop("toy-sdre")
        registry.OPTIONS.pop("toy-sdre")


@pytest.fixture(scope="module")
def static_recording():
    """2 s at 100 Hz of a finer plant (ky=3,ex=1) held at its equilibrium under a 1.5 N pull."""
    plant = GVSModel(ROBOT, "ky=3,ex=1", Loads(gravity=G))
    u = np.array([-1.5])
    st = solve_statics(plant, u)
    y = plant.tendons(st.q)[1]
    tip = plant.tip(st.q)[0]
    t = np.arange(200) / 100.0
    rec = Recording(t, np.tile(y, (len(t), 1)), np.tile(u, (len(t), 1)), t[::2], np.tile(tip, (len(t[::2]), 1)),
                    metadata={"gravity": "0, 0, -9.81"})
    return rec, tip


def test_pod_spec_from_python_through_estimate_recording(static_recording):
    rec, tip = static_recording
    rep = estimate_recording(rec, ROBOT, ObserverSettings(basis="pod:dof=2"))
    assert rep.model.n == 2 and rep.model.basis.spec.startswith("pod:dof=2")
    # the same basis by hand: the same estimates
    m = GVSModel(ROBOT, resolve_basis("pod:dof=2", ROBOT, G), Loads(gravity=G))
    ref = estimate_recording(rec, m)
    assert np.array_equal(rep.q, ref.q)
    # against the finer plant's own equilibrium: the estimate has settled near it
    assert np.all(np.isfinite(rep.tip))
    defl = np.linalg.norm(tip - [ROBOT.rod.L, 0, 0])
    assert defl > 0.02      # a real bend, not the straight rod
    assert np.linalg.norm(rep.tip[-1] - tip) < 0.1 * defl
    with pytest.raises(InputError) as e:
        estimate_recording(rec, ROBOT, ObserverSettings(), Q=3.0)
    assert e.value.field == "Q"


def test_the_sweep_default_basis_is_the_clis():
    from tendoscope.setups.observers import default_observer_basis
    from tendoscope.simulation.basis_fit import parse_pod_spec
    from tendoscope.sweep.spec import parse_spec

    spec = parse_spec({"plant": {"robot": "paper-3tendon"}, "grid": {"plant": {"tendons": [[1], [1, 2, 3]]}}})
    got = {tuple(t["settings"]["plant.tendons"]): t["settings"]["estimator.basis"] for t in spec.tasks()}
    three = preset("paper-3tendon")
    one = three.replace(tendons=three.tendons[:1])
    assert got == {(1,): parse_pod_spec(default_observer_basis(one)).spec,
                   (1, 2, 3): parse_pod_spec(default_observer_basis(three)).spec}
    assert got[(1,)] != got[(1, 2, 3)]
    # a pod: spec is a valid sweep basis; a bad one names the key
    assert parse_spec({"estimator": {"basis": "pod:dof=2"}}).base["estimator.basis"].startswith("pod:dof=2")
    with pytest.raises(InputError) as e:
        parse_spec({"estimator": {"basis": "pod:dof=0"}})
    assert "estimator.basis" in e.value.field
