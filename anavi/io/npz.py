"""Reading the NumPy ``.npz`` side files of the stages (navigability grids, acoustic maps)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def read_npz(path: str | Path, keys: Sequence[str], what: str, error: type[Exception] = ValueError,
             optional: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """The arrays ``keys`` (and those of ``optional`` that are present) of an ``.npz`` file (no pickles).

    Parameters
    ----------
    path : the file
    keys : arrays that must be present
    what : what the file holds, for messages (e.g. ``"navigability grid"``)
    error : exception class raised (its message names the file)
    optional : arrays read when present

    Raises
    ------
    error
        When the file is missing, is not a readable NPZ, or lacks one of ``keys``.
    """
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: {what} not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in keys if k not in z.files]
            if missing:
                raise error(f"{path}: not a {what} (no {missing[0]!r} array)")
            return {k: z[k] for k in (*keys, *(o for o in optional if o in z.files))}
    except error:
        raise
    except Exception as err:  # noqa: BLE001 (zipfile, ValueError, OSError on corrupt files)
        raise error(f"{path}: not a readable NPZ ({type(err).__name__}: {err})") from None
