"""Set-ups: the built-in robots and every constant of the paper's and the prototype's
set-ups (:mod:`~tendoscope.setups.paper`, :mod:`~tendoscope.setups.prototype`).

This layer sits just above the robot description (:mod:`tendoscope.model.robot`) and imports
nothing else of tendoscope, so every other layer may use it.
"""

from __future__ import annotations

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
:func:`tendoscope.model.robotfile.resolve_robot`): robots identified from measurements,
each file stating its provenance."""

SLACK_TENSION = 0.05
"""[N] the usual slack threshold of the estimators (``--slack-tension``): a tendon at or
below it carries no force and its length reading leaves the sample's correction. Above the
0.02 N resolution of the CRL gauges and their filter ringing near slack (at most 0.05 N on
the development runs, setups.crl.CRL_TENSION_RINGING), well below any working tension."""
