"""The shaper registry: every torque-request shaper of the tip-in chain, by name (no numpy: the CLI reads it).

The designs are in :mod:`drivenvh.physics.shaping`; the tip-in chain that applies them is
:mod:`drivenvh.runners.tipin_chain`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Shaper:
    """One shaper: its name (``controller.shaper``, ``--shaper``), a one-line description, and
    whether its request is independent of the response (open loop: fixed before the run)."""

    name: str
    description: str
    open_loop: bool


SHAPERS: dict[str, Shaper] = {s.name: s for s in (
    Shaper("none", "the driver's demand unshaped", False),
    Shaper("lowpass", "Butterworth lowpass of the demand", True),
    Shaper("precomp", "pre-compensator: notch of the shuffle mode, a better-damped pole pair instead", True),
    Shaper("ramp", "ramp over one damped period of the model", True),
    Shaper("twostep", "two-step (zero-vibration) input", True),
    Shaper("feedback", "measured engine-speed feedback (active damping)", False),
    Shaper("predict", "model-predicted speed feedback", False),
    Shaper("zvd", "zero-vibration-and-derivative impulse shaper: three impulses over one damped period", True),
    Shaper("zvdd", "ZVDD impulse shaper: four impulses over 1.5 damped periods, flatter still", True),
    Shaper("ei", "extra-insensitive impulse shaper: residual ei_tolerance at the model frequency", True),
    Shaper("multimode", "ZV shapers of the shuffle and of second_mode_frequency, convolved", True),
    Shaper("lti", "user filter controller.lti: transfer function or zeros/poles/gain, checked", True),
)}

SHAPER_NAMES = tuple(SHAPERS)
OPEN_LOOP_SHAPERS = tuple(name for name, s in SHAPERS.items() if s.open_loop)
