"""The engine's free-field IR at the reference distance: what the transfer gains are measured against.

:func:`free_field_ir` simulates the direct sound alone (the backend's
:meth:`~anavi.acoustics.backends.base.AcousticBackend.direct_only`, every other setting kept) in an anechoic
14 x 10 x 6 m box, source and listener 1 m apart and 3 m from the nearest surface.  See
:mod:`anavi.acoustics.transfer` for the gains.
"""

from __future__ import annotations

import numpy as np

from anavi.acoustics.material_assignment import MaterialTable
from anavi.acoustics.transfer import REFERENCE_DISTANCE_M
from anavi.scenes.boxes import shoebox

__all__ = ["free_field_ir"]

_BOX_M = (14.0, 10.0, 6.0)
_SOURCE_M = (3.0, 5.0, 3.0)


def free_field_ir(backend, distance_m: float = REFERENCE_DISTANCE_M) -> np.ndarray:
    """The engine's free-field IR at ``distance_m``: its direct sound alone, in an anechoic box.

    Parameters
    ----------
    backend : an :class:`~anavi.acoustics.backends.base.AcousticBackend` (its settings are kept; only the
        direct path is simulated: :meth:`~anavi.acoustics.backends.base.AcousticBackend.direct_only`)
    distance_m : m, source -> listener

    Returns
    -------
    (N,) float64 IR at ``backend.sample_rate``.  Deterministic (the direct path has no random rays).
    """
    mesh = shoebox(*_BOX_M)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=1.0, scattering=0.0)
    src = np.array(_SOURCE_M)
    lis = src + np.array([[float(distance_m), 0.0, 0.0]])
    irs = backend.direct_only().simulate(mesh, table, src, lis, calls=1)
    return np.asarray(irs[0][0], dtype=np.float64)
