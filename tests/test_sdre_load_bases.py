"""SDRE load estimation that does no harm on other bases (issue 19, item 5: "load
augmentation must not degrade the shape estimate when there is no load ... for any basis").

On the shipped example (one tendon, no load; an independent PyElastica recording) the tip
force ``Fz`` is seen well at rest (56 mm/N of tendon length) but only weakly at the bent
states of the run (1-20 mm/N, changing sign). There a 1 mm tendon-length error takes a large
load to explain and moves the tip 5-10 mm, while the SDRE without a load does not follow a
constant tendon-length error at all. With only the load model's slow decay the load
integrated the model's own tendon-length error (about -4.5 mm on ``ky=3,ex=0``, which cannot
shorten) into a phantom load of -0.1 N: 8.1 -> 11.4 mm mean tip error with ``--load tip``.
The SDRE now lets the load decay at ``SDRE_LOAD_WEAK_DECAY`` along such directions
(``SDREObserver._load_decay``): 8.26 mm (8.09 mm without ``--load``), phantom below 10 mN.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from tendoscope.estimation.load import LoadAugmentation
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.setups.observers import SDRE_LOAD_WEAK_DECAY

SLICE_S = 12.0
"""[s] the first part of the example: on main before the fix the phantom load had reached
-56 mN by 9-12 s (mean over that window; the tip error there 11.2 mm against 8.0 mm without
``--load``)."""


@pytest.fixture(scope="module")
def example_slice():
    from tendoscope.experiment.recording import load_recording
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(example_path("identified"))
    rec = load_recording(example_path("recording"), 1, robot_length=robot.rod.L, warn=False)
    k, km = rec.t <= SLICE_S, rec.mocap_t <= SLICE_S
    rec.t, rec.y_a, rec.u_a = rec.t[k], rec.y_a[k], rec.u_a[k]
    rec.mocap_t, rec.tip, rec.markers = rec.mocap_t[km], rec.tip[km], rec.markers[km]
    return rec, robot


def test_load_on_a_basis_without_elongation_does_no_harm_on_the_unloaded_example(example_slice):
    from tendoscope.estimation.setup import ObserverSettings
    from tendoscope.experiment.evaluation import estimate_recording

    rec, robot = example_slice
    out = {}
    for load in (None, [robot.rod.L]):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rep = estimate_recording(rec, robot, ObserverSettings(basis="ky=3,ex=0", load_points=load),
                                     gravity=rec.gravity)
        assert rep.counts == {"ok": len(rec.t)}, rep.counts    # no Riccati failure, no fallback
        out[load is not None] = rep
    e0, e1 = float(np.mean(out[False].tip_error)), float(np.mean(out[True].tip_error))
    # before: 8.12 -> 8.57 mm over this slice (11.4 mm over the whole run), phantom -56 mN;
    # with the decay, |Fz| below 10 mN and no harm
    assert np.max(np.abs(out[True].load)) < 0.025, np.max(np.abs(out[True].load))
    assert e1 <= max(1.05 * e0, e0 + 0.3e-3), (e0, e1)


def test_the_weak_decay_leaves_a_well_seen_load_alone():
    """At rest the one-tendon ``Fz`` is seen well (static gain 20 times ``weak_gain``): the
    extra decay there is below 1 % of ``SDRE_LOAD_WEAK_DECAY``; the load-cell offset and
    other augmentations get none."""
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups import preset

    m = GVSModel(preset("prototype"), "ky=3,ex=0", Loads((0.0, 0.0, -9.81)))
    obs = SDREObserver(m, load=LoadAugmentation(m))
    n2 = 2 * m.n
    base = obs.load.sdc(np.zeros(obs.nx), None, None)
    s = obs._load_decay(obs.load.sdc(np.zeros(obs.nx), None, None))
    extra = base.A[n2:, n2:] - s.A[n2:, n2:]
    assert obs.load.n_w == 1 and 0.0 <= extra[0, 0] < 0.01 * SDRE_LOAD_WEAK_DECAY
    # a bent state where the tip force is nearly along the tip tangent: decays at the full rate
    q = np.zeros(m.n)
    q[0] = 9.0                       # [1/m] about 130 degrees of bending over the rod
    x = np.concatenate([q, np.zeros(m.n + 1)])
    base = obs.load.sdc(x, None, None)
    s = obs._load_decay(obs.load.sdc(x, None, None))
    extra = base.A[n2:, n2:] - s.A[n2:, n2:]
    sig = obs.load._last_svd[0][0]
    assert sig < obs.load.weak_gain * 4, sig
    assert extra[0, 0] > 0.5 * SDRE_LOAD_WEAK_DECAY, (extra, sig / obs.load.weak_gain)
    # three tendons, two components: the load's shift SDRE_LOAD_ALPHA switches on (psi = 1/2)
    # at a gain (10 / 1)^(1/4) = 1.78 times higher than alpha's, so that along a weak direction
    # the shifted design rate stays below the decay there (stable design)
    from tendoscope.setups.observers import SDRE_ALPHA, SDRE_LOAD_ALPHA

    three = GVSModel(preset("paper-3tendon"), "ky=1,kz=1,ex=0", Loads((0.0, 0.0, -9.81)))
    o3 = SDREObserver(three, load=LoadAugmentation(three))
    assert o3.load.n_w == 2 and o3._weak_decay == SDRE_LOAD_WEAK_DECAY
    n3 = 2 * three.n
    # at rest both directions are seen well: the design shifts them at about SDRE_LOAD_ALPHA
    assert _rest_load_shift(o3, three) == pytest.approx(SDRE_LOAD_ALPHA, rel=0.05)
    checked = 0
    for bend in (6.0, 7.0, 8.0, 9.0, 12.0, 13.0):     # [1/m] about ky: strongly bent states
        q = np.zeros(three.n)
        q[0] = bend
        s = o3._load_decay(o3.load.sdc(np.concatenate([q, np.zeros(three.n + 2)]), None, None))
        F = o3._design(s.A)[n3:, n3:] + SDRE_ALPHA * np.eye(2)   # what the Riccati solver sees
        sig, Vt = o3.load._last_svd
        for i in np.flatnonzero(sig < 2.8 * o3.load.weak_gain):
            # main before the fix: +0.01 to +1.1 /s here (an unstable, barely observable mode:
            # Riccati failures); now -0.5 to -1.1 /s
            assert Vt[i] @ F @ Vt[i] < -0.4, (bend, sig[i] / o3.load.weak_gain, Vt[i] @ F @ Vt[i])
            checked += 1
    assert checked >= 6


def _rest_load_shift(obs, model):
    """[1/s] the smallest decay shift the SDRE's design gives a load direction at rest
    (``_design(A) + alpha I - A`` on the load block, over the right singular directions of
    the static map there: the rate the Riccati equation is asked for beyond ``A``)."""
    n2 = 2 * model.n
    s = obs._load_decay(obs.load.sdc(np.zeros(obs.nx), None, None))
    F = obs._design(s.A) + obs.alpha * np.eye(obs.nx) - s.A
    Vt = obs.load._last_svd[1]
    return min(float(v @ F[n2:, n2:] @ v) for v in Vt)


@pytest.mark.parametrize("alpha", [0.0, 0.3, 1.0])
def test_the_load_shift_applies_to_well_seen_directions_for_any_alpha(alpha):
    """``alpha`` = 0 is a valid decay shift; the load's own shift ``SDRE_LOAD_ALPHA`` must
    still apply along the directions the tendons see well (at rest, three tendons). Its
    switch was moved by ``(load_alpha / alpha)^(1/4)``: at ``alpha`` = 0 a gain of 7e75, so
    the shift never applied (-0.0016/s at rest instead of about 10/s). The ratio is now taken
    against the ``alpha`` the switch was chosen for (``SDRE_ALPHA``) or more."""
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups import preset
    from tendoscope.setups.observers import SDRE_LOAD_ALPHA

    three = GVSModel(preset("paper-3tendon"), "ky=1,kz=1,ex=0", Loads((0.0, 0.0, -9.81)))
    o = SDREObserver(three, load=LoadAugmentation(three), alpha=alpha)
    assert o.load_alpha == SDRE_LOAD_ALPHA
    assert _rest_load_shift(o, three) > 5.0, alpha
