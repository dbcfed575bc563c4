"""The paper's two real-world tables as data, and their arithmetic reproduced from it.

Files (CSV with ``#`` comment lines naming the source, under ``anavi/recordings/reference/``):

* ``paper_table_apartment.csv``: main paper, ``tab:soundmeasure`` (bedroom in an apartment): the ANP's
  predicted max dB of the IR and its normalised value per listener position, and per robot (Stretch fast
  forward, Unitree Go2 running) the real dB, the paper's predicted dB and the error.
* ``paper_table_house.csv``: appendix, ``tab:sparkles`` (bedroom in a single family house): real dB per
  position with line-of-sight and outside-room flags.

:func:`reproduce_apartment_table` recomputes the paper's predicted dB (normalised x the origin's real dB,
e.g. 0.68 x 76 = 51.68 dB) and errors (real - predicted) and sets them beside the printed values.  It also
shows two things the printed table hides: the printed normalised values are ``max dB / 128`` truncated
(87.9 / 128 = 0.687 is printed 0.68), and the physically consistent estimate ``source + max dB - 120``
(e.g. 76 + 87.9 - 120 = 43.9 dB) is far from the real level where the linear approximation is close.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd

from anavi.recordings.compare import DB_NORM, paper_linear_db, physical_db
from anavi.recordings.manifest import parse_direction

__all__ = ["ROBOTS", "paper_table", "reproduce_apartment_table", "reproduce_house_table"]

ROBOTS = ("stretch", "go2")  # Hello Robot Stretch (fast forward), Unitree Go2 (running)
_FILES = {"apartment": "paper_table_apartment.csv", "house": "paper_table_house.csv"}


def paper_table(name: str) -> pd.DataFrame:
    """One of the paper's real-world tables (``"apartment"`` or ``"house"``) as printed.

    Returns
    -------
    DataFrame with the CSV's columns plus ``distance_m``, ``direction_deg``, ``offset_x_m``, ``offset_y_m``
    parsed from ``position`` (+x east, +y north; ``direction_deg`` NaN at the origin); the house table's
    yes/no flags become booleans.
    """
    if name not in _FILES:
        raise KeyError(f"paper_table: unknown table {name!r} (known: {', '.join(_FILES)})")
    with resources.files("anavi.recordings").joinpath("reference").joinpath(_FILES[name]).open("r") as f:
        df = pd.read_csv(f, comment="#")
    parsed = [parse_direction(p) for p in df["position"]]
    df["direction_deg"] = [np.nan if d is None else d for d, _, _, _ in parsed]
    df["offset_x_m"] = [x for _, x, _, _ in parsed]
    df["offset_y_m"] = [y for _, _, y, _ in parsed]
    df["distance_m"] = [r for _, _, _, r in parsed]
    for col in ("line_of_sight", "outside_room"):
        if col in df:
            df[col] = df[col].map({"yes": True, "no": False})
    return df


def reproduce_apartment_table() -> pd.DataFrame:
    """The apartment table's arithmetic recomputed from its own numbers.

    Returns
    -------
    DataFrame, one row per listener position (the origin row gives the source dB), with per robot ``r``:
    ``r_source_db`` (the origin's real dB), ``r_pred_db_printed`` / ``r_pred_db`` (normalised printed x
    source), ``r_error_db_printed`` / ``r_error_db`` (real - pred), ``r_pred_db_untruncated`` (max dB / 128 x
    source), ``r_physical_db`` (source + max dB - 120) and ``r_physical_error_db``; plus
    ``normalised_untruncated`` = max dB / 128.
    """
    t = paper_table("apartment")
    origin = t[t["distance_m"] == 0].iloc[0]
    rows = t[t["distance_m"] > 0].reset_index(drop=True)
    out = rows[["position", "distance_m", "direction_deg", "predicted_max_db_ir", "predicted_normalised"]].copy()
    out["normalised_untruncated"] = rows["predicted_max_db_ir"] / DB_NORM
    for r in ROBOTS:
        src = float(origin[f"{r}_real_db"])
        out[f"{r}_source_db"] = src
        out[f"{r}_real_db"] = rows[f"{r}_real_db"]
        out[f"{r}_pred_db_printed"] = rows[f"{r}_pred_db"]
        out[f"{r}_pred_db"] = np.round(paper_linear_db(rows["predicted_normalised"], src), 6)
        out[f"{r}_error_db_printed"] = rows[f"{r}_error_db"]
        out[f"{r}_error_db"] = np.round(rows[f"{r}_real_db"] - out[f"{r}_pred_db"], 6)
        out[f"{r}_pred_db_untruncated"] = paper_linear_db(out["normalised_untruncated"], src)
        out[f"{r}_physical_db"] = physical_db(rows["predicted_max_db_ir"], src)
        out[f"{r}_physical_error_db"] = rows[f"{r}_real_db"] - out[f"{r}_physical_db"]
    return out


def reproduce_house_table() -> pd.DataFrame:
    """The house table with parsed positions and the Stretch-Go2 level difference per position (dB)."""
    t = paper_table("house")
    t["go2_minus_stretch_db"] = t["go2_real_db"] - t["stretch_real_db"]
    return t
