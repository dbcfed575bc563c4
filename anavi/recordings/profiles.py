"""Action profiles: the level at the robot of each robot action, over takes (what the planner reads).

One row per (robot, action, speed, level_unit) from the recordings of role ``source`` whose status is
``ok``: the arithmetic mean and sample standard deviation (ddof 1; NaN for a single take) of the takes'
``laeq_db``, ``lafmax_db`` and ``lzfmax_db``, the number of takes ``n`` and the mean ``velocity_m_s`` of the
takes that give one.  Calibrated (dB SPL) and uncalibrated (dBFS) takes are never mixed: ``level_unit`` is
part of the key.  Columns: :data:`anavi.schemas.ACTION_PROFILES`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from anavi.schemas import ACTION_PROFILES

__all__ = ["PROFILE_KEYS", "action_profiles", "source_level"]

PROFILE_KEYS = ("robot", "action", "speed", "level_unit")
_LEVELS = ("laeq_db", "lafmax_db", "lzfmax_db")


def _sd(v: np.ndarray) -> float:
    return float(np.std(v, ddof=1)) if v.size > 1 else float("nan")


def action_profiles(recordings: pd.DataFrame) -> pd.DataFrame:
    """Source level per robot action from a ``recordings`` table.

    Parameters
    ----------
    recordings : DataFrame with the :data:`anavi.schemas.RECORDINGS` columns (extra rows of role
        ``listener`` or status ``error`` are ignored)

    Returns
    -------
    DataFrame with exactly the :data:`anavi.schemas.ACTION_PROFILES` columns, sorted by robot, action, speed
    (empty when there is no usable source recording).
    """
    cols = ACTION_PROFILES.names
    if recordings.empty:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    src = recordings[(recordings["role"] == "source") & (recordings["status"] == "ok")]
    rows = []
    for key, g in src.groupby(list(PROFILE_KEYS), sort=True):
        row = dict(zip(PROFILE_KEYS, key))
        vel = g["velocity_m_s"].dropna().to_numpy(dtype=float)
        row["velocity_m_s"] = float(vel.mean()) if vel.size else None
        row["n"] = len(g)
        for k in _LEVELS:
            v = g[k].to_numpy(dtype=float)
            row[k] = float(v.mean())
            row[k.replace("_db", "_sd_db")] = _sd(v)
        row["sessions"] = ",".join(sorted(set(g["session"])))
        row["recording_ids"] = ",".join(g["recording_id"])
        rows.append(row)
    if not rows:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    return pd.DataFrame(rows)[list(cols)]


def source_level(profiles: pd.DataFrame, robot: str, action: str, speed: str, level: str = "lafmax_db",
                 level_unit: str = "dB SPL") -> float | None:
    """The profile's mean ``level`` of one action (``laeq_db``, ``lafmax_db`` or ``lzfmax_db``), or None."""
    m = profiles[(profiles["robot"] == robot) & (profiles["action"] == action) & (profiles["speed"] == speed)
                 & (profiles["level_unit"] == level_unit)]
    return None if m.empty else float(m[level].iloc[0])
