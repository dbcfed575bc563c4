"""The glue of every DVC stage: read the config, call the library, write the outputs.

One module per stage (``anavi/stages/<stage>.py``, so that DVC reruns only the stage whose glue
changed), re-exported here.  Each stage is split into a *plan* (what units of work exist), a *unit*
function that does one unit (one scene, one chunk of robot positions) and writes its own files into
the stage's staging folder, and a *finish* function that writes the stage's tables.

``anavi.stages.plan_rir`` and ``from anavi.stages import plan_rir`` work as always, but a stage's module
is imported when one of its names is first used: a stage's process and its Dask workers do not import
every other stage's libraries (scipy.signal and scipy.stats for the recordings, ...) to run one stage.  The Prefect
flows in ``flows/`` fan the units out; nothing here imports Prefect.

Only this package and ``cli.py`` read or write files named by params.
"""

from __future__ import annotations

import importlib
from typing import Any

#: module -> the names this package re-exports from it
_EXPORTS: dict[str, tuple[str, ...]] = {
    "anavi.acoustics.storage": ("decode_ir", "encode_ir"),
    "anavi.stages.common": ("SAMPLES", "contact_sheet_png", "png_bytes", "read_scenes", "samples_dir",
        "stable_seed"),
    "anavi.stages.evaluate": ("PREDICTIONS", "finish_evaluate", "map_scene", "maps_metrics", "plan_evaluate",
        "plan_map_scenes", "predict_run", "read_samples"),
    "anavi.stages.labels": ("finish_labels", "label_partition", "plan_labels"),
    "anavi.stages.maps": ("MapsScene", "MapsSettings", "MapsUnit", "finish_maps", "maps_unit_key",
        "maps_units", "plan_maps", "run_maps_unit", "simulate_level_map", "write_maps_unit"),
    "anavi.stages.plan": ("finish_plan", "plan_plan", "plan_query", "plan_scene"),
    "anavi.stages.poses": ("build_poses", "finish_poses", "plan_poses"),
    "anavi.stages.recordings": ("RecordingsPlan", "calibrate_recordings", "calibration_for",
        "finish_recordings", "make_predictor", "plan_recordings", "predictor_checkpoint",
        "process_recording"),
    "anavi.stages.report": ("code_version", "read_report_inputs", "write_report"),
    "anavi.stages.rir": ("RirChunk", "finish_rir", "plan_rir", "rir_unit_key", "simulate_chunk",
        "write_rir_chunk"),
    "anavi.stages.scenes": ("SceneSpec", "build_scene", "finish_scenes", "import_meshes", "import_scene_id",
        "plan_scenes", "split_counts"),
    "anavi.stages.views": ("ViewsChunk", "finish_views", "plan_views", "render_chunk", "robot_positions",
        "views_unit_key", "write_views_chunk"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)  # noqa: PLE0605 (the names of _EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name]), name)
    globals()[name] = value  # later lookups do not come back here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))
