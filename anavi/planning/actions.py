"""The robot's actions: velocities, each with the sound level it makes at the robot.

An :class:`Action` is one way to drive along an edge: at ``speed_m_s`` for ``length / speed_m_s``
seconds, emitting ``source_db``.  With a recorded spectrum (``plan.action`` names an action profile of the
``recordings`` stage, :func:`with_spectra`) every action carries its A-weighted octave levels at 1 m in free
field and the planner works in dB(A) at the listeners (:mod:`anavi.planning.cost`); without, ``source_db`` is
the paper's source level at the robot and the levels follow the paper's linear arithmetic.  The defaults of ``params.yaml`` ``plan.actions`` are slow 0.25 m/s at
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
    source_db : level of the robot's own sound: with ``band_db`` its LAeq at 1 m in free field, dB(A) (the
        energy sum of the bands); without, the paper's source level at the robot, dB SPL
    band_db : (B,) the sound's A-weighted octave-band levels at 1 m in free field, dB(A) (the gains' bands;
        NaN: no level in that band), or None (the paper's linear arithmetic: ``source_db + max_db - 120``)
    spectrum_of : the recorded action profile (``robot/action/speed``) the spectrum comes from
    """

    name: str
    speed_m_s: float
    source_db: float
    band_db: tuple[float, ...] | None = None
    spectrum_of: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise PlanningError("action: the name must not be empty")
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s > 0):
            raise PlanningError(f"action {self.name!r}: speed_m_s must be finite and > 0, got {self.speed_m_s}")
        if not math.isfinite(self.source_db):
            raise PlanningError(f"action {self.name!r}: source_db must be finite, got {self.source_db}")
        if self.band_db is not None:
            object.__setattr__(self, "band_db", tuple(float(v) for v in self.band_db))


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


def _band_columns(bands_hz) -> list[str]:
    from anavi.acoustics.transfer import band_tag

    return [f"band_laeq_1m_db_{band_tag(fc)}" for fc in bands_hz]


def with_spectra(actions: Sequence[Action], path: str | Path, profile: str, bands_hz: Sequence[float]
                 ) -> tuple[tuple[Action, ...], dict[str, str]]:
    """The actions with the octave spectrum of a recorded action profile (the planner then works in dB(A)).

    ``profile`` is ``robot/action/speed`` of ``path`` (``action_profiles.parquet`` of the ``recordings`` stage,
    calibrated rows).  A driving action whose name is the ``speed`` of a profile of the same robot and action
    (``stretch/move_forward/slow`` for ``slow``) takes that profile's own spectrum and level (``laeq_1m_db``);
    the others take the named profile's spectrum shifted to their ``source_db`` (read as LAeq at 1 m, dB(A)).

    Returns
    -------
    (actions, origin): ``origin[name]`` says where the action's spectrum and level came from.

    Raises
    ------
    PlanningError
        An unreadable file, or a profile name it does not hold (the message lists the known ones).
    """
    import numpy as np
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_parquet(path)
    except Exception as err:  # noqa: BLE001 -- OSError and Arrow errors
        raise PlanningError(f"{path}: cannot read action profiles ({type(err).__name__}: {err})") from None
    cols = _band_columns(bands_hz)
    missing = [c for c in (*cols, "laeq_1m_db", "level_unit") if c not in df.columns]
    if missing:
        raise PlanningError(f"{path}: action profiles lack column {missing[0]!r} (rerun the recordings stage)")
    df = df[df["level_unit"] == "dB SPL"]
    names = [f"{r.robot}/{r.action}/{r.speed}" for r in df.itertuples()]
    by_name = dict(zip(names, df.to_dict("records")))
    if profile not in by_name:
        raise PlanningError(f"plan.action: unknown action profile {profile!r} (known: {', '.join(names) or 'none'})")
    named = by_name[profile]
    robot, kind, _ = profile.split("/", 2)
    base = np.array([float(named[c]) for c in cols])
    out, origin = [], {}
    for a in check_actions(actions):
        own = by_name.get(f"{robot}/{kind}/{a.name}")
        if own is not None:
            band, level = [float(own[c]) for c in cols], float(own["laeq_1m_db"])
            origin[a.name] = f"recordings ({robot}/{kind}/{a.name})"
            src = f"{robot}/{kind}/{a.name}"
        else:
            shift = a.source_db - float(named["laeq_1m_db"])
            band, level = (base + shift).tolist(), a.source_db
            origin[a.name] = f"params level, spectrum of {profile}"
            src = profile
        out.append(Action(a.name, a.speed_m_s, level, tuple(band), src))
    return tuple(out), origin

