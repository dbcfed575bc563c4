"""The robot's actions: velocities, each with the sound level it makes at the robot.

An :class:`Action` is one way to drive along an edge: at ``speed_m_s`` for ``length / speed_m_s``
seconds, emitting ``source_db`` (dB SPL near the robot, as the recordings' action profiles measure it:
LAeq at the robot's position).  The defaults of ``params.yaml`` ``plan.actions`` are slow 0.25 m/s at
62 dB, normal 0.5 m/s at 70 dB and fast 1.0 m/s at 76 dB (the paper's Stretch "fast forward" source
level is 76 dB).  When the ``recordings`` stage has measured the robot's action profiles
(``action_profiles.csv``), :func:`actions_from_profiles` takes the levels (LAeq, dB SPL) from there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from anavi.planning.graph import PlanningError

#: The columns of ``action_profiles.csv`` that the planner reads.
PROFILE_COLUMNS = ("robot", "action", "speed", "laeq_db")


@dataclass(frozen=True)
class Action:
    """One velocity of the robot.

    Attributes
    ----------
    name : e.g. ``slow``, ``normal``, ``fast``
    speed_m_s : driving speed, m/s (> 0)
    source_db : level of the robot's own sound at the robot, dB SPL
    """

    name: str
    speed_m_s: float
    source_db: float

    def __post_init__(self) -> None:
        if not self.name:
            raise PlanningError("action: the name must not be empty")
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s > 0):
            raise PlanningError(f"action {self.name!r}: speed_m_s must be finite and > 0, got {self.speed_m_s}")
        if not math.isfinite(self.source_db):
            raise PlanningError(f"action {self.name!r}: source_db must be finite, got {self.source_db}")


def check_actions(actions: Sequence[Action]) -> tuple[Action, ...]:
    """The actions as a tuple, checked: at least one, unique names."""
    actions = tuple(actions)
    if not actions:
        raise PlanningError("the planner needs at least one action")
    names = [a.name for a in actions]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise PlanningError(f"action names must be unique, {dup[0]!r} appears twice")
    return actions


def actions_from_params(blocks) -> tuple[Action, ...]:
    """Actions of ``plan.actions`` (items with ``name``, ``speed_m_s``, ``source_db``)."""
    return check_actions(Action(b.name, float(b.speed_m_s), float(b.source_db)) for b in blocks)


def actions_from_profiles(path: str | Path, robot: str, defaults: Sequence[Action]
                          ) -> tuple[tuple[Action, ...], dict[str, str]]:
    """Actions whose source levels come from the recordings' action profiles.

    Rows of ``robot`` (case-insensitive) in dB SPL (a ``level_unit`` column, when present, must read
    ``dB SPL``: uncalibrated dBFS levels are never used) are matched to each default action by name: a
    row belongs to action ``fast`` when its ``speed`` or its ``action`` column reads ``fast``
    (case-insensitive).  Several matching rows (action kinds) are energy-averaged:
    ``10 log10(mean(10^(laeq_db / 10)))``.  Actions without a matching row keep their default level;
    speeds always stay those of ``defaults``.

    Parameters
    ----------
    path : ``action_profiles.csv`` or ``.parquet`` (columns ``robot``, ``action``, ``speed``, ``laeq_db``, ...)
    robot : which robot's profiles to use (``plan.robot``)
    defaults : the actions of ``plan.actions``

    Returns
    -------
    (actions, origin) where ``origin[name]`` is ``"recordings"`` or ``"params"``.

    Raises
    ------
    PlanningError
        An unreadable file, a file without the needed columns, or a ``laeq_db`` that is not a finite
        number (naming the row).
    """
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path, dtype=str)
    except Exception as err:  # noqa: BLE001 -- OSError, parser and Arrow errors
        raise PlanningError(f"{path}: cannot read action profiles ({type(err).__name__}: {err})") from None
    missing = [c for c in PROFILE_COLUMNS if c not in df.columns]
    if missing:
        raise PlanningError(f"{path}: action profiles lack column {missing[0]!r}")
    levels: dict[str, list[float]] = {}
    for k, row in enumerate(df.to_dict("records")):
        if str(row["robot"]).strip().lower() != robot.lower():
            continue
        if "level_unit" in row and str(row["level_unit"]).strip() != "dB SPL":
            continue
        keys = {str(row["speed"]).strip().lower(), str(row["action"]).strip().lower()}
        for a in defaults:
            if a.name.lower() in keys:
                try:
                    level = float(row["laeq_db"])
                except (TypeError, ValueError):
                    level = float("nan")
                if not math.isfinite(level):
                    raise PlanningError(f"{path}: row {k + 1}: laeq_db {row['laeq_db']!r} is not a finite number")
                levels.setdefault(a.name, []).append(level)
    out, origin = [], {}
    for a in defaults:
        vals = levels.get(a.name)
        if vals:
            mean = 10.0 * math.log10(sum(10.0 ** (v / 10.0) for v in vals) / len(vals))
            out.append(Action(a.name, a.speed_m_s, mean))
            origin[a.name] = "recordings"
        else:
            out.append(a)
            origin[a.name] = "params"
    return check_actions(out), origin
