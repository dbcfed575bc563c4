"""The resolutions engine-free stages round their floats to before writing them.

``scenes`` and ``poses`` must write the same bytes on every x86-64 CPU.  Their arithmetic is IEEE and the
same everywhere except where a library picks a code path by the CPU: numpy's AVX-512 builds of the float64
transcendental functions (``arctan2``, ``sin``, ...; SVML, a few ULP from the AVX2/SSE path), OpenBLAS'
kernel per core type (``np.dot`` in trimesh's transforms of an imported mesh) and Embree's ray kernels per
ISA (float32 hit distances of the navigability grid).  Those differ in the last bits only, so each such
float is rounded to a stated resolution far above that noise and far below anything acoustic or visual:
a value moves to another step only when it lies within ~1e-9 of a step's edge (vertices, coordinates,
angles) or ~1e-3 of it (ray-cast floor heights).

==========================  ============  ==========================================================
what                        resolution    where
==========================  ============  ==========================================================
mesh vertices               1 um          ``anavi.stages.scenes.build_scene`` (before the PLY, stats)
floor heights (Embree)      1 mm          ``anavi.scenes.navigability.compute_navigability``
pose coordinates, lengths   1 um          ``anavi.scenes.sampling.sample_poses``
pose directions             1e-6 degree   ``anavi.scenes.sampling.sample_poses``
==========================  ============  ==========================================================

``tests/test_cpu_independence.py`` runs ``scenes`` and ``poses`` under other CPUs' code paths and compares
the bytes.
"""

from __future__ import annotations

import numpy as np

#: Mesh vertices, sample coordinates and lengths derived from them, m.
LENGTH_RESOLUTION_M = 1e-6
#: Floor heights from Embree's float32 ray hits, m.
FLOOR_RESOLUTION_M = 1e-3
#: Directions, degrees.
ANGLE_RESOLUTION_DEG = 1e-6


def quantise(x, resolution: float) -> np.ndarray:
    """``x`` rounded to the nearest multiple of ``resolution`` (float64; NaN stays NaN, -0.0 becomes 0.0).

    ``resolution`` must be ``1 / n`` for an integer ``n`` (1e-3, 1e-6): the value is ``rint(x * n) / n``,
    the double nearest to ``k / n``, so a value already on the grid (0.1, 2.5) is unchanged.
    """
    n = round(1.0 / resolution)
    if n < 1 or abs(n * resolution - 1.0) > 1e-12:
        raise ValueError(f"quantise: resolution must be 1/n for an integer n, got {resolution}")
    return np.rint(np.asarray(x, dtype=np.float64) * n) / n + 0.0
