"""Noise-aware planning: paths that trade travel time against the robot's noise at the listeners.

* :mod:`~anavi.planning.graph` -- :class:`PlanGraph`, the navigability grid coarsened into blocks,
  8-connected; :func:`build_graph`; errors :class:`PlanningError`, :class:`NoFeasiblePath`.
* :mod:`~anavi.planning.actions` -- :class:`Action` (speed, source level), levels from params or from
  the recordings' action profiles.
* :mod:`~anavi.planning.presets` -- situations (``video_call``, ``sleeping``, ``headphones``,
  ``empty_home``) as lambda + hard limit.
* :mod:`~anavi.planning.cost` -- :class:`Listener`, :class:`NoiseField` (max dB per listener and node
  from the simulator, a model or the distance heuristic), edge costs ``time + lambda x exposure``,
  :func:`judge` (exposure, Leq and peak level of a path).
* :mod:`~anavi.planning.search` -- :func:`plan_path` (networkx A*, admissible heuristic), :class:`PlannedPath`.
* :mod:`~anavi.planning.picture` -- the bird's-eye picture of shortest and quiet paths, the Pareto curve.
* :mod:`~anavi.planning.evaluate` -- random triples, every cost source judged by the simulator, averages.
"""

from anavi.planning.actions import Action, actions_from_params, actions_from_profiles, check_actions
from anavi.planning.cost import (
    EXPOSURE_REF_DB,
    EdgeCosts,
    Listener,
    NoiseField,
    PathNoise,
    check_listeners,
    distance_field,
    edge_costs,
    field_from_rasters,
    judge,
)
from anavi.planning.graph import NoFeasiblePath, PlanGraph, PlanningError, build_graph
from anavi.planning.presets import PRESETS, Preset, check_lambda, get_preset
from anavi.planning.search import PlannedPath, astar, plan_path

__all__ = [
    "EXPOSURE_REF_DB", "PRESETS", "Action", "EdgeCosts", "Listener", "NoFeasiblePath", "NoiseField", "PathNoise",
    "PlanGraph", "PlannedPath", "PlanningError", "Preset", "actions_from_params", "actions_from_profiles", "astar",
    "build_graph", "check_actions", "check_lambda", "check_listeners", "distance_field", "edge_costs",
    "field_from_rasters", "get_preset", "judge", "plan_path",
]
