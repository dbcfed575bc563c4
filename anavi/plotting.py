"""One lock for every Matplotlib figure anavi draws.

Matplotlib is not thread-safe: its FreeType font objects are shared process-wide, and two threads
drawing text at once abort the interpreter (seen with the thread-pool task runner drawing two scene
previews).  Every function that builds or saves a figure is decorated with :func:`serialised`.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import TypeVar

MPL_LOCK = threading.RLock()

F = TypeVar("F", bound=Callable)


def serialised(fn: F) -> F:
    """Run ``fn`` while holding :data:`MPL_LOCK` (re-entrant, so decorated functions may nest)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with MPL_LOCK:
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


@serialised
def png_bytes(fig) -> bytes:
    """PNG bytes of a Matplotlib figure (110 dpi, tight box; :func:`anavi.png.figure_png`: the same bytes on
    every CPU); closes it."""
    import matplotlib.pyplot as plt

    from anavi.png import figure_png

    png = figure_png(fig, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return png
