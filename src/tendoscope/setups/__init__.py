"""Set-ups: the built-in robots and every constant of the paper's and the prototype's
set-ups (:mod:`~tendoscope.setups.paper`, :mod:`~tendoscope.setups.prototype`).

This layer sits just above the robot description (:mod:`tendoscope.model.robot`, the robot
files of :mod:`tendoscope.model.robotfile`, the strain bases) and imports nothing above the
model, so every other layer may use it. :func:`resolve_robot` (a preset name or a robot file)
lives here rather than in the robot-file reader, so that the model layer never imports the
set-ups: names of robots are a set-up's business, robot files the model's.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from tendoscope.errors import InputError
from tendoscope.model.robot import Robot
from tendoscope.setups.paper import paper_robot
from tendoscope.setups.prototype import prototype_robot


def preset(name: str) -> Robot:
    """A built-in robot by name; see :data:`PRESETS`."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise InputError("robot", name, "one of " + ", ".join(sorted(PRESETS)) + " or a robot .toml file") from None


PRESETS: dict[str, Callable[[], Robot]] = {
    "paper-1tendon": lambda: paper_robot(1),
    "paper-3tendon": lambda: paper_robot(3),
    "prototype": prototype_robot,
}

DATA_ROBOTS: dict[str, str] = {
    "crl-tdcr": "crl-tdcr.toml",
}
"""Shipped robot files in ``tendoscope/data`` resolvable by name (``--robot crl-tdcr``;
:func:`resolve_robot`): robots identified from measurements,
each file stating its provenance."""

SLACK_TENSION = 0.05
"""[N] the usual slack threshold of the estimators (``--slack-tension``): a tendon at or
below it carries no force and its length reading leaves the sample's correction. Above the
0.02 N resolution of the CRL gauges and their filter ringing near slack (at most 0.05 N on
the development runs, setups.crl.CRL_TENSION_RINGING), well below any working tension."""

def resolve_robot(name_or_path: str | os.PathLike) -> Robot:
    """A preset by name (see :data:`PRESETS`), a shipped robot file by name
    (:data:`DATA_ROBOTS`, e.g. ``crl-tdcr``) or a robot ``.toml`` file
    (:func:`tendoscope.model.robotfile.load_robot`)."""
    from tendoscope.model.robotfile import load_robot

    s = os.fspath(name_or_path)
    if s in PRESETS:
        return preset(s)
    if s in DATA_ROBOTS:
        from importlib import resources

        return load_robot(os.fspath(resources.files("tendoscope") / "data" / DATA_ROBOTS[s]))
    if s.endswith(".toml") or os.sep in s or os.path.exists(s):
        if not os.path.exists(s):
            raise InputError("robot", s, "one of " + ", ".join(sorted(PRESETS) + sorted(DATA_ROBOTS))
                             + " or an existing robot .toml file", full=True)
        return load_robot(s)
    return preset(s)  # raises InputError listing the presets
