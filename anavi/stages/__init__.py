"""The glue of every DVC stage: read the config, call the library, write the outputs.

One module per stage (``anavi/stages/<stage>.py``, so that DVC reruns only the stage whose glue
changed), re-exported here.  Each stage is split into a *plan* (what units of work exist), a *unit*
function that does one unit (one scene, one chunk of robot positions) and writes its own files into
the stage's staging folder, and a *finish* function that writes the stage's tables.  The Prefect
flows in ``flows/`` fan the units out; nothing here imports Prefect.

Only this package and ``cli.py`` read or write files named by params.
"""

from anavi.acoustics.storage import decode_ir, encode_ir
from anavi.stages.common import SAMPLES, contact_sheet_png, png_bytes, read_scenes, samples_dir, stable_seed
from anavi.stages.evaluate import (
    PREDICTIONS,
    finish_evaluate,
    map_scene,
    maps_metrics,
    plan_evaluate,
    plan_map_scenes,
    predict_run,
    read_samples,
)
from anavi.stages.labels import finish_labels, label_checks, label_partition, plan_labels, swapped_sample
from anavi.stages.maps import (
    MapsScene,
    MapsSettings,
    MapsUnit,
    finish_maps,
    maps_unit_key,
    maps_units,
    plan_maps,
    run_maps_unit,
    simulate_level_map,
    write_maps_unit,
)
from anavi.stages.plan import finish_plan, plan_plan, plan_query, plan_scene
from anavi.stages.poses import build_poses, finish_poses, plan_poses
from anavi.stages.recordings import (
    RecordingsPlan,
    calibrate_recordings,
    calibration_for,
    finish_recordings,
    make_predictor,
    plan_recordings,
    predictor_checkpoint,
    process_recording,
)
from anavi.stages.report import code_version, read_report_inputs, write_report
from anavi.stages.rir import (
    RirChunk,
    checks_dir,
    finish_rir,
    plan_rir,
    rir_summary,
    rir_unit_key,
    simulate_chunk,
    write_rir_chunk,
)
from anavi.stages.scenes import (
    SceneSpec,
    build_scene,
    finish_scenes,
    import_meshes,
    import_scene_id,
    plan_scenes,
    split_counts,
)
from anavi.stages.views import (
    ViewsChunk,
    export_view,
    finish_views,
    plan_views,
    render_chunk,
    robot_positions,
    views_unit_key,
    write_views_chunk,
)

__all__ = [
    "SAMPLES", "RirChunk", "SceneSpec", "build_poses", "build_scene", "contact_sheet_png",
    "decode_ir", "encode_ir", "finish_labels", "finish_poses", "finish_rir", "finish_scenes", "finish_views",
    "import_meshes", "import_scene_id", "label_partition", "plan_labels", "plan_poses", "plan_rir",
    "plan_scenes", "plan_views", "export_view", "render_chunk", "ViewsChunk", "views_unit_key", "write_views_chunk",
    "png_bytes", "read_scenes", "rir_unit_key", "robot_positions",
    "samples_dir", "simulate_chunk", "split_counts", "stable_seed", "write_rir_chunk", "checks_dir", "rir_summary",
    "label_checks", "swapped_sample",
    "PREDICTIONS", "finish_evaluate", "map_scene", "maps_metrics", "plan_evaluate", "plan_map_scenes",
    "predict_run", "read_samples",
    "code_version", "read_report_inputs", "write_report",
    "MapsScene", "MapsSettings", "MapsUnit", "finish_maps", "maps_unit_key", "maps_units", "plan_maps",
    "run_maps_unit", "simulate_level_map", "write_maps_unit",
    "RecordingsPlan", "calibrate_recordings", "calibration_for", "finish_recordings", "make_predictor",
    "plan_recordings", "predictor_checkpoint", "process_recording",
    "finish_plan", "plan_plan", "plan_query", "plan_scene",
]
