"""Named social situations: a noise weight lambda and a hard limit at the listeners for each.

====================  ======  ============  ============================================================
preset                lambda  limit (dB)    why
====================  ======  ============  ============================================================
``empty_home``        0       none          nobody to disturb: the fastest path
``headphones``        0.1     none          the listener wears headphones: noise matters a little
``video_call``        1       50            a normal voice gives about 60 dB at 1 m (ANSI S3.5 "normal"
                                            vocal effort): keep the robot 10 dB below the speech
``sleeping``          10      45            WHO Guidelines for Community Noise (1999): single noise
                                            events in a bedroom should stay below 45 dB LAmax
====================  ======  ============  ============================================================

lambda is in seconds of travel per second of exposure at the reference level (``plan.exposure_ref_db``,
30 dB by default; see :mod:`anavi.planning.cost`): with ``video_call`` a second of 40 dB at a listener of
weight 1 costs as much as ten seconds of driving.  The limit applies to every listener of a query
(a listener's own ``limit_db`` wins) and to the level of every cell the robot passes through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from anavi.planning.graph import PlanningError


@dataclass(frozen=True)
class Preset:
    """A situation: its noise weight, its hard limit at the listeners and a description."""

    name: str
    noise_lambda: float
    limit_db: float | None
    description: str


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("empty_home", 0.0, None, "nobody to disturb: the fastest path"),
        Preset("headphones", 0.1, None, "the listener wears headphones: noise matters a little"),
        Preset("video_call", 1.0, 50.0, "a call: keep the robot 10 dB below a normal voice (~60 dB)"),
        Preset("sleeping", 10.0, 45.0, "a sleeper: WHO night guideline, single events below 45 dB LAmax"),
    )
}


def get_preset(name: str) -> Preset:
    """The preset of that name.

    Raises
    ------
    PlanningError
        An unknown name (the message lists the known ones).
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise PlanningError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}") from None


def check_lambda(value: float) -> float:
    """A noise weight lambda: finite and >= 0."""
    try:
        lam = float(value)
    except (TypeError, ValueError):
        raise PlanningError(f"lambda must be a number, got {value!r}") from None
    if not math.isfinite(lam) or lam < 0:
        raise PlanningError(f"lambda must be finite and >= 0, got {value!r}")
    return lam
