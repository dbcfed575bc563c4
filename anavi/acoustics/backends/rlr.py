"""The SoundSpaces 2.0 engine (RLRAudioPropagation) as an anavi backend.

Licence: the engine (``rlr-audio-propagation`` on PyPI) is CC-BY-NC 4.0, non-commercial use only;
the pyroomacoustics backend is the permissively licensed alternative.

How a scene reaches the engine
------------------------------
* One engine object holds the whole mesh.  Faces are passed in one group per acoustic material id
  (``SceneMesh.acoustic_ids``: the database id, or ``SURFACE_ID_BASE + k`` for the scene's surface
  material ``k``), each
  group under a unique label ``anavi_mat_NNNN`` (fixed width, so no label is a substring of
  another: the engine matches a group's name to a material whose ``labels`` contain it,
  case-insensitively, and falls back to ``Default``).
* The material database is a JSON file written to a temporary directory from the scene's
  :class:`~anavi.acoustics.material_assignment.MaterialTable`:
  ``{"materials": [{"name", "labels", "absorption", "scattering", "transmission", "damping",
  "density", "speed"}]}`` with band values as flat ``[f_Hz, value, f_Hz, value, ...]`` lists.  A
  ``Default`` entry (the database's default material) is included but never used.  ``damping``,
  ``density`` and ``speed`` are required by the loader and were measured to have no effect on the
  IRs; zero damping and the database's nominal density/speed are written.
* Mesh normals face the air (anavi's convention is the engine's).  Listeners are mono
  (omnidirectional), all listeners of one source share one engine context; every
  :meth:`RlrBackend.simulate` call uses a fresh context.

Determinism and averaging
-------------------------
With ``thread_count`` 1 a fresh context reproduces an IR bit for bit; successive ``simulate()``
calls on one context differ (label sd ~0.6 dB).  ``simulate(..., calls=n)`` therefore runs ``n``
successive engine calls on one fresh context: the ``n`` realisations are distinct, and the whole
result is still deterministic for fixed inputs.  With 2+ threads results may differ between runs.

Engine quirks handled here (measured with rlr-audio-propagation 0.0.1)
----------------------------------------------------------------------
* ``frequency_bands`` takes effect only as 4, 8 or 16 (1-3 act as 4, 5-7 as 8, > 8 as 16): other
  values are rejected rather than silently changed.
* ``max_ir_length`` does not shorten the IRs: the backend truncates them to ``max_ir_length_s``.
* ``direct`` and ``indirect`` both off makes the engine return nothing: rejected.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from anavi.acoustics.backends.base import (
    AcousticBackend,
    AcousticInputError,
    SimulationError,
    check_calls,
    check_ir,
    check_positions,
)
from anavi.config import RlrParams, block_dict
from anavi.semantics.materials import DEFAULT_MATERIAL, material
from anavi.semantics.mesh import SceneMesh

#: ``frequency_bands`` values the engine honours.
SUPPORTED_BANDS: tuple[int, ...] = (4, 8, 16)

# RlrParams field -> rlr.Config attribute
_CONFIG_FIELDS: dict[str, str] = {
    "sample_rate": "sample_rate",
    "frequency_bands": "frequency_bands",
    "indirect_ray_count": "indirect_ray_count",
    "indirect_ray_depth": "indirect_ray_depth",
    "source_ray_count": "source_ray_count",
    "source_ray_depth": "source_ray_depth",
    "direct_ray_count": "direct_ray_count",
    "max_diffraction_order": "max_diffraction_order",
    "max_ir_length_s": "max_ir_length",
    "direct": "direct",
    "indirect": "indirect",
    "diffraction": "diffraction",
    "transmission": "transmission",
    "thread_count": "thread_count",
    "unit_scale": "unit_scale",
    "global_volume": "global_volume",
}


@contextmanager
def _quiet_stdout():
    """Silence the C++ engine's writes to file descriptor 1 while the block runs."""
    import sys

    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (e.g. captured by a test runner)
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _engine_version() -> str:
    try:
        return version("rlr-audio-propagation")
    except PackageNotFoundError:  # pragma: no cover - the package is a hard dependency
        return "unknown"


def material_label(mat_id: int) -> str:
    """The engine label of material id ``mat_id`` (unique, never a substring of another)."""
    return f"anavi_mat_{int(mat_id):04d}"


def _pairs(bands_hz, values) -> list[float]:
    return [float(x) for f, v in zip(bands_hz, values) for x in (f, v)]


def material_database(materials) -> dict:
    """The engine's material JSON (as a dict) for a :class:`MaterialTable`.

    Returns
    -------
    dict
        ``{"materials": [...]}``: a ``Default`` entry, then one entry per material id labelled
        :func:`material_label`.
    """
    bands = materials.bands_hz
    zero_damping = [float(bands[0]), 0.0, float(bands[-1]), 0.0]

    def entry(name, label, absorption, scattering, transmission, db_name):
        m = material(db_name)
        return {"name": name, "labels": [label], "absorption": _pairs(bands, absorption),
                "scattering": _pairs(bands, scattering), "transmission": _pairs(bands, transmission),
                "damping": zero_damping, "density": float(m.density_kg_m3), "speed": float(m.speed_m_s)}

    d = material(DEFAULT_MATERIAL)
    out = [entry("Default", "default", d.absorption, d.scattering, d.transmission, DEFAULT_MATERIAL)]
    for i, mid in enumerate(materials.material_ids):
        out.append(entry(f"{materials.name_of(int(mid))} ({material_label(mid)})", material_label(mid),
                         materials.absorption[i], materials.scattering[i], materials.transmission[i],
                         materials.base_of(int(mid))))
    return {"materials": out}


class RlrBackend(AcousticBackend):
    """RLRAudioPropagation (SoundSpaces 2.0's engine) with :class:`~anavi.config.RlrParams`.

    Parameters
    ----------
    params : RlrParams
        Every engine setting (defaults as SoundSpaces; ``global_volume`` 0.25 as habitat-sim).

    Raises
    ------
    AcousticInputError
        A setting the engine cannot honour (``frequency_bands`` not 4/8/16, nothing to simulate).
    """

    name = "rlr"

    def __init__(self, params: RlrParams | None = None):
        params = RlrParams() if params is None else params
        if params.frequency_bands not in SUPPORTED_BANDS:
            raise AcousticInputError(
                f"rir.rlr.frequency_bands: the engine supports {', '.join(map(str, SUPPORTED_BANDS))} bands "
                f"(1-3 act as 4, 5-7 as 8, more as 16), got {params.frequency_bands}")
        if not (params.direct or params.indirect):
            raise AcousticInputError("rir.rlr: direct and indirect are both false: the engine returns no audio")
        self.params = params
        self.sample_rate = int(params.sample_rate)

    def direct_only(self) -> RlrBackend:
        """This engine with the direct path only (``indirect``, ``diffraction``, ``transmission`` off)."""
        return RlrBackend(self.params.model_copy(update={"indirect": False, "diffraction": False,
                                                          "transmission": False}))

    # ------------------------------------------------------------------ config
    def _config(self):
        import rlr_audio_propagation as rlr

        cfg = rlr.Config()
        for field, attr in _CONFIG_FIELDS.items():
            value = getattr(self.params, field)
            setattr(cfg, attr, float(value) if isinstance(value, float) or field == "sample_rate" else value)
        return cfg

    def settings(self) -> dict:
        """The backend's full configuration.

        Returns
        -------
        dict
            ``backend``, ``engine`` (package and version), ``params`` (the RlrParams block),
            ``engine_config`` (every attribute of the engine's ``Config`` after applying the params,
            including engine defaults anavi does not set), ``channel_layout``, ``ir_truncation_s``
            and ``averaging``.
        """
        cfg = self._config()
        engine_cfg = {}
        for attr in sorted(a for a in dir(cfg) if not a.startswith("_")):
            value = getattr(cfg, attr)
            if callable(value):
                continue
            engine_cfg[attr] = list(value) if isinstance(value, (list, tuple)) else value
        return {
            "backend": self.name,
            "engine": f"rlr-audio-propagation {_engine_version()}",
            "params": block_dict(self.params),
            "engine_config": engine_cfg,
            "channel_layout": "mono",
            "material_labels": "one face group per material id, label anavi_mat_NNNN",
            "ir_truncation_s": float(self.params.max_ir_length_s),
            "averaging": "calls = successive simulate() on one fresh context",
        }

    # ------------------------------------------------------------------ simulate
    def simulate(self, mesh: SceneMesh, materials, source_xyz, listeners_xyz, calls: int = 1):
        """IRs from the engine; see :meth:`AcousticBackend.simulate`.

        Returns
        -------
        list of ``calls`` lists of ``K`` 1-D float32 arrays, Hz = :attr:`sample_rate`
            Mono IRs, truncated to ``max_ir_length_s``.
        """
        calls = check_calls(calls)
        materials.check_covers(mesh)
        src, lis = check_positions(mesh, source_xyz, listeners_xyz)
        return self._simulate_checked(mesh, materials, src, lis, calls)

    def build_context(self, mesh: SceneMesh, material_json: Path, src: np.ndarray, lis: np.ndarray):
        """A fresh engine context holding the mesh (one face group per material), the source and
        ``K`` mono listeners; no checks (see :meth:`simulate`).  ``material_json`` is the file of
        :func:`material_database`.  Returns the ``rlr_audio_propagation.Context``."""
        import rlr_audio_propagation as rlr

        with _quiet_stdout():  # the engine prints "CreateContext: Context created" per context
            ctx = rlr.Context(self._config())
        ctx.set_material_database_json(str(material_json))
        ctx.add_object()
        ctx.add_mesh_vertices(mesh.vertices.ravel().tolist())
        acoustic = mesh.acoustic_ids
        for mid in np.unique(acoustic):
            faces = mesh.faces[acoustic == mid]
            ctx.add_mesh_indices(faces.ravel().tolist(), 3, material_label(int(mid)))
        ctx.finalize_object_mesh(0)
        ctx.add_source()
        ctx.set_source_position(0, np.asarray(src, dtype=float).tolist())
        for k, pos in enumerate(np.asarray(lis, dtype=float)):
            ctx.add_listener(rlr.ChannelLayout(rlr.ChannelLayoutType.Mono, 1))
            ctx.set_listener_position(k, pos.tolist())
        return ctx

    def _simulate_checked(self, mesh, materials, src, lis, calls):

        max_len = round(self.params.max_ir_length_s * self.sample_rate)
        with tempfile.TemporaryDirectory(prefix="anavi_rlr_") as tmp:
            db_path = Path(tmp) / "materials.json"
            db_path.write_text(json.dumps(material_database(materials)))
            try:
                ctx = self.build_context(mesh, db_path, src, lis)
            except Exception as err:  # the bindings raise SystemError without a message
                raise SimulationError(f"rlr: could not build the engine scene ({type(err).__name__}: {err})") from err
            out = []
            for c in range(calls):
                try:
                    t0 = time.perf_counter()
                    ctx.simulate()
                    self.engine_seconds += time.perf_counter() - t0
                    irs = [np.asarray(ctx.get_ir_channel(k, 0, 0), dtype=np.float32) for k in range(len(lis))]
                except Exception as err:
                    raise SimulationError(f"rlr: simulate() call {c} failed ({type(err).__name__}: {err})") from err
                out.append([check_ir(ir, f"rlr: call {c}, listener {k}")[:max_len] for k, ir in enumerate(irs)])
        return out
