"""The glue of every DVC stage: read the config, call the library, write the outputs.

One module per stage (``anavi/stages/<stage>.py``, so that DVC reruns only the stage whose glue
changed), re-exported here lazily: importing one stage's glue does not import the others, so a
process pays only for the libraries its own stage needs.  Each stage is split into a *plan* (what
units of work exist), a *unit* function that does one unit (one scene, one chunk of robot positions)
and writes its own files into the stage's staging folder, and a *finish* function that writes the
stage's tables.  The Prefect flows in ``flows/`` fan the units out; nothing here imports Prefect.

Only this package and ``anavi.cli`` read or write files named by params.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the module that defines it
_EXPORTS: dict[str, str] = {
    "MapsScene": "anavi.stages.maps",
    "MapsSettings": "anavi.stages.maps",
    "MapsUnit": "anavi.stages.maps",
    "PREDICTIONS": "anavi.stages.evaluate",
    "RecordingsPlan": "anavi.stages.recordings",
    "RirChunk": "anavi.stages.rir",
    "SAMPLES": "anavi.stages.common",
    "SceneSpec": "anavi.stages.scenes",
    "SimulatedChunk": "anavi.stages.rir",
    "ViewsChunk": "anavi.stages.views",
    "build_poses": "anavi.stages.poses",
    "build_scene": "anavi.stages.scenes",
    "calibrate_recordings": "anavi.stages.recordings",
    "calibration_for": "anavi.stages.recordings",
    "checks_dir": "anavi.stages.common",
    "code_version": "anavi.stages.report",
    "contact_sheet_png": "anavi.stages.common",
    "decode_ir": "anavi.acoustics.ir_codec",
    "encode_ir": "anavi.acoustics.ir_codec",
    "export_view": "anavi.stages.views",
    "finish_evaluate": "anavi.stages.evaluate",
    "finish_labels": "anavi.stages.labels",
    "finish_maps": "anavi.stages.maps",
    "finish_plan": "anavi.stages.plan",
    "finish_poses": "anavi.stages.poses",
    "finish_recordings": "anavi.stages.recordings",
    "finish_rir": "anavi.stages.rir",
    "finish_scenes": "anavi.stages.scenes",
    "finish_views": "anavi.stages.views",
    "import_meshes": "anavi.stages.scenes",
    "import_scene_id": "anavi.stages.scenes",
    "label_checks": "anavi.stages.labels",
    "label_partition": "anavi.stages.labels",
    "make_predictor": "anavi.stages.recordings",
    "map_scene": "anavi.stages.evaluate",
    "maps_metrics": "anavi.stages.evaluate",
    "maps_unit_key": "anavi.stages.maps",
    "maps_units": "anavi.stages.maps",
    "plan_evaluate": "anavi.stages.evaluate",
    "plan_labels": "anavi.stages.labels",
    "plan_map_scenes": "anavi.stages.evaluate",
    "plan_maps": "anavi.stages.maps",
    "path_planning_units": "anavi.stages.plan",
    "plan_poses": "anavi.stages.poses",
    "plan_query": "anavi.stages.plan",
    "plan_recordings": "anavi.stages.recordings",
    "plan_rir": "anavi.stages.rir",
    "plan_scene": "anavi.stages.plan",
    "plan_scenes": "anavi.stages.scenes",
    "plan_views": "anavi.stages.views",
    "png_bytes": "anavi.stages.common",
    "predict_run": "anavi.stages.evaluate",
    "predictor_checkpoint": "anavi.stages.recordings",
    "process_recording": "anavi.stages.recordings",
    "read_report_inputs": "anavi.stages.report",
    "read_samples": "anavi.stages.evaluate",
    "read_scenes": "anavi.stages.common",
    "render_chunk": "anavi.stages.views",
    "rir_summary": "anavi.stages.rir",
    "rir_unit_key": "anavi.stages.rir",
    "robot_positions": "anavi.stages.views",
    "run_maps_unit": "anavi.stages.maps",
    "samples_dir": "anavi.stages.common",
    "simulate_chunk": "anavi.stages.rir",
    "simulate_level_map": "anavi.stages.maps",
    "split_counts": "anavi.stages.scenes",
    "stable_seed": "anavi.stages.common",
    "swapped_sample": "anavi.stages.labels",
    "views_unit_key": "anavi.stages.views",
    "write_maps_unit": "anavi.stages.maps",
    "write_report": "anavi.stages.report",
    "write_rir_chunk": "anavi.stages.rir",
    "write_views_chunk": "anavi.stages.views",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import the defining module on first use of a re-exported name (PEP 562)."""
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
