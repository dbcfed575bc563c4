"""Acoustic simulator backends behind one interface (:class:`AcousticBackend`).

``rlr``: SoundSpaces 2.0's RLRAudioPropagation (CC-BY-NC 4.0, what the paper used).
``pyroomacoustics``: image sources + ray tracing (MIT), no transmission through walls.
"""

from __future__ import annotations

from anavi.acoustics.backends.base import (
    AcousticBackend,
    AcousticInputError,
    SimulationError,
    check_positions,
    inside_solid,
)
from anavi.config import RirParams

__all__ = ["AcousticBackend", "AcousticInputError", "SimulationError", "check_positions", "inside_solid",
           "make_backend"]


def make_backend(params: RirParams) -> AcousticBackend:
    """The backend named by ``params.backend``, configured by its params block.

    Raises
    ------
    AcousticInputError
        A setting the chosen engine cannot honour.
    """
    if params.backend == "rlr":
        from anavi.acoustics.backends.rlr import RlrBackend

        return RlrBackend(params.rlr)
    if params.backend == "pyroomacoustics":
        from anavi.acoustics.backends.pra import PyroomacousticsBackend

        return PyroomacousticsBackend(params.pyroomacoustics)
    raise AcousticInputError(f"rir.backend: unknown backend {params.backend!r}; expected rlr or pyroomacoustics")
