"""Batch evaluation of the planner: random start/goal/listener triples, every cost source, one judge.

For each triple the *shortest* path (lambda = 0: fastest, top speed, no limits: what a noise-unaware
robot drives) and, for each cost source (``simulator``, a model, ``distance``) and each lambda, the
*quiet* path planned with that source's noise field are judged by the simulator: their sound exposure
level and peak level at the listener, their travel time.  The judge is an independent realisation of
the simulator's map (other engine calls, ``LevelMap.judge_db``), so the ``simulator`` source is not
judged on the very draw of random rays it planned on; each row also carries the exposure judged on the
planning realisation (``insample_*``), whose difference is the in-sample optimism.  The differences to
the shortest path (``d_exposure_db``, ``d_peak_db``, ``time_overhead_pct``) are averaged per source and
lambda (the Pareto curve) and, at the stage's lambda, reported in the summary.

Pure functions: graphs, noise fields and a ``numpy.random.Generator`` in, rows (dicts) out.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from anavi.planning.actions import Action
from anavi.planning.cost import EXPOSURE_REF_DB, EdgeCosts, Listener, NoiseField, edge_costs
from anavi.planning.graph import NoFeasiblePath, PlanGraph, PlanningError
from anavi.planning.search import PlannedPath, plan_path

#: Columns of the per-path results table, in order (``share_<action>`` columns follow).
RESULT_COLUMNS = (
    "triple", "scene_id", "listener", "listener_x", "listener_y", "start_x", "start_y", "goal_x", "goal_y",
    "source", "noise_lambda", "main", "limit_db", "feasible", "time_s", "length_m", "exposure_db", "leq_db",
    "peak_db", "predicted_exposure_db", "predicted_peak_db", "shortest_time_s", "shortest_exposure_db",
    "shortest_peak_db", "time_overhead_pct", "d_exposure_db", "d_peak_db", "path_changed", "insample_exposure_db",
    "insample_d_exposure_db",
)  # rows also hold ``plan_ms`` (search time): a fact of the run, not written with the results


#: A quiet path counts as changed (not just another shortest path) when it takes this much longer ...
CHANGED_TIME = 1e-3
#: ... or its exposure differs from the shortest path's by more than this, dB.
CHANGED_DB = 0.01
#: Time budgets (overhead vs the shortest path, %) at which the summary compares the sources' Pareto fronts.
BUDGETS_PCT = (10.0, 25.0, 50.0, 100.0, 200.0)
#: Bootstrap resamples (of the triples) behind the 95 % intervals of the summary's comparisons.
N_BOOT = 1000


@dataclass(frozen=True)
class Triple:
    """One query of the evaluation: a scene, a listener (index into the scene's anchors), start and goal nodes."""

    triple: int
    scene_id: str
    listener: int
    start: int
    goal: int


def sample_triples(scene_id: str, graph: PlanGraph, fields: Sequence[Sequence[NoiseField]], n: int,
                   rng: np.random.Generator, min_start_goal_m: float, first_id: int = 0,
                   max_tries: int = 200) -> list[Triple]:
    """``n`` random (listener, start, goal) triples of one scene.

    The listener is drawn uniformly among the scene's anchors; start and goal uniformly among the nodes
    where every field of that listener has a value, in the largest component of those nodes, at least
    ``min_start_goal_m`` apart (straight line).

    Parameters
    ----------
    scene_id : the scene
    graph : its planning graph
    fields : per listener anchor, the noise fields of every cost source (each with that one listener)
    n : number of triples
    rng : random generator
    min_start_goal_m : smallest straight-line start-goal distance, m
    first_id : id of the first triple
    max_tries : draws per triple before giving up

    Raises
    ------
    PlanningError
        When a listener's map leaves no two nodes that far apart.
    """
    cand = []
    for k, fs in enumerate(fields):
        known = np.all([np.isfinite(f.max_db).all(axis=0) for f in fs], axis=0)
        nodes = np.flatnonzero(known)
        if len(nodes) < 2:
            raise PlanningError(f"scene {scene_id}: the noise maps of listener {k} cover fewer than 2 nodes")
        comp = graph.component[nodes]
        main = np.bincount(comp).argmax()
        cand.append(nodes[comp == main])
    out = []
    for t in range(n):
        for _ in range(max_tries):
            k = int(rng.integers(len(fields)))
            s, g = (int(v) for v in rng.choice(cand[k], 2, replace=False))
            if math.dist(graph.xy[s], graph.xy[g]) >= min_start_goal_m:
                out.append(Triple(first_id + t, scene_id, k, s, g))
                break
        else:
            raise PlanningError(f"scene {scene_id}: found no start and goal {min_start_goal_m:g} m apart on the "
                                f"noise maps in {max_tries} draws (lower plan.min_start_goal_m)")
    return out


class CostCache:
    """Edge costs per (listener, source, lambda, limit), computed once per scene."""

    def __init__(self, graph: PlanGraph, actions: Sequence[Action], ref_db: float) -> None:
        self.graph, self.actions, self.ref_db = graph, tuple(actions), ref_db
        self._c: dict[tuple, EdgeCosts] = {}

    def get(self, key: tuple, field: NoiseField, lam: float) -> EdgeCosts:
        if key not in self._c:
            self._c[key] = edge_costs(self.graph, field, self.actions, lam, self.ref_db)
        return self._c[key]


def _with_limit(field: NoiseField, limit_db: float | None) -> NoiseField:
    return field.with_listeners([Listener(li.xy, li.weight, limit_db, li.name) for li in field.listeners])


def _xy(graph: PlanGraph, node: int) -> tuple[float, float]:
    return float(graph.xy[node, 0]), float(graph.xy[node, 1])


def evaluate_triple(triple: Triple, graph: PlanGraph, fields: Mapping[str, NoiseField], judge_source: str,
                    actions: Sequence[Action], lambdas: Sequence[float], main_lambda: float,
                    limit_db: float | None = None, ref_db: float = EXPOSURE_REF_DB,
                    cache: CostCache | None = None, judge: NoiseField | None = None
                    ) -> tuple[list[dict], dict[str, PlannedPath]]:
    """Plan and judge one triple with every source and lambda.

    Parameters
    ----------
    triple : the query
    graph : the scene's planning graph
    fields : source name -> noise field of the triple's listener (weight 1)
    judge_source : the key of ``fields`` holding the simulator's planning realisation (``simulator``): it
        judges every path in sample (``insample_*`` columns)
    actions : the robot's actions
    lambdas : the Pareto grid (planned without limits)
    main_lambda : the stage's lambda (planned with ``limit_db``)
    limit_db : hard limit at the listener for the main lambda's paths (None: none)
    ref_db : exposure reference level, dB
    cache : edge costs shared between the triples of a scene
    judge : the independent realisation of the simulator's field that judges every path (default:
        ``fields[judge_source]``, i.e. in sample)

    Returns
    -------
    (rows, paths): one row per (source, lambda) plus the ``shortest`` row; the main lambda's paths by
    source plus ``shortest`` (for pictures).
    """
    cache = cache or CostCache(graph, actions, ref_db)
    insample = fields[judge_source]
    judge_field = insample if judge is None else judge
    li = judge_field.listeners[0]
    start, goal = _xy(graph, triple.start), _xy(graph, triple.goal)
    base = {"triple": triple.triple, "scene_id": triple.scene_id, "listener": triple.listener,
            "listener_x": li.xy[0], "listener_y": li.xy[1], "start_x": start[0], "start_y": start[1],
            "goal_x": goal[0], "goal_y": goal[1]}

    def run(source: str, lam: float, limit: float | None) -> tuple[PlannedPath | None, float]:
        f = fields[source] if limit is None else _with_limit(fields[source], limit)
        costs = cache.get((triple.listener, source, float(lam), limit), f, lam)
        t0 = time.perf_counter()
        try:
            p = plan_path(graph, f, actions, start, goal, lam, ref_db, costs=costs)
        except NoFeasiblePath:
            p = None
        return p, (time.perf_counter() - t0) * 1e3

    shortest, ms = run(judge_source, 0.0, None)
    assert shortest is not None  # no limits: endpoints are connected by construction
    sj = shortest.judge(judge_field)
    ref = {"shortest_time_s": shortest.time_s, "shortest_exposure_db": float(sj.exposure_db[0]),
           "shortest_peak_db": float(sj.peak_db[0]),
           "_insample_shortest_exposure_db": float(shortest.judge(insample).exposure_db[0])}
    judges = (judge_field, insample)
    rows = [_row(base, "shortest", 0.0, False, None, shortest, judge_field, judges, ref, shortest, ms)]
    paths: dict[str, PlannedPath] = {"shortest": shortest}
    grid = sorted({float(v) for v in lambdas})
    for source in fields:
        for lam in grid:
            p, ms = run(source, lam, None)
            rows.append(_row(base, source, lam, False, None, p, fields[source], judges, ref, shortest, ms))
        p, ms = run(source, main_lambda, limit_db)
        rows.append(_row(base, source, main_lambda, True, limit_db, p, fields[source], judges, ref, shortest, ms))
        if p is not None:
            paths[source] = p
    return rows, paths


def _row(base: dict, source: str, lam: float, main: bool, limit: float | None, path: PlannedPath | None,
         own: NoiseField, judges: tuple[NoiseField, NoiseField], ref: dict, shortest: PlannedPath,
         ms: float) -> dict:
    judge_field, insample = judges
    row = {**base, "source": source, "noise_lambda": float(lam), "main": bool(main),
           "limit_db": float("nan") if limit is None else float(limit), "feasible": path is not None,
           **{k: v for k, v in ref.items() if not k.startswith("_")}, "plan_ms": round(ms, 3)}
    nan = float("nan")
    if path is None:
        row.update({k: nan for k in ("time_s", "length_m", "exposure_db", "leq_db", "peak_db",
                                     "predicted_exposure_db", "predicted_peak_db", "time_overhead_pct",
                                     "d_exposure_db", "d_peak_db", "insample_exposure_db", "insample_d_exposure_db")})
        row["path_changed"] = False
        row.update({f"share_{a.name}": nan for a in shortest.actions})
        return row
    j, own_j = path.judge(judge_field), path.judge(own)
    inj = float(path.judge(insample).exposure_db[0])
    row.update({
        "insample_exposure_db": inj, "insample_d_exposure_db": inj - ref["_insample_shortest_exposure_db"],
        "time_s": path.time_s, "length_m": path.length_m, "exposure_db": float(j.exposure_db[0]),
        "leq_db": float(j.leq_db[0]), "peak_db": float(j.peak_db[0]),
        "predicted_exposure_db": float(own_j.exposure_db[0]), "predicted_peak_db": float(own_j.peak_db[0]),
        "time_overhead_pct": 100.0 * (path.time_s / ref["shortest_time_s"] - 1.0) if ref["shortest_time_s"] > 0
        else 0.0,
        "d_exposure_db": float(j.exposure_db[0]) - ref["shortest_exposure_db"],
        "d_peak_db": float(j.peak_db[0]) - ref["shortest_peak_db"],
        "path_changed": bool(path.time_s > ref["shortest_time_s"] * (1 + CHANGED_TIME)
                             or abs(float(j.exposure_db[0]) - ref["shortest_exposure_db"]) > CHANGED_DB),
    })
    row.update({f"share_{k}": v for k, v in path.action_shares().items()})
    return row


def _mean(rows: Sequence[Mapping], key: str) -> float:
    v = np.array([r[key] for r in rows], dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def _sd(rows: Sequence[Mapping], key: str) -> float:
    v = np.array([r[key] for r in rows], dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.std(ddof=1)) if len(v) > 1 else float("nan")


def pareto_points(rows: Sequence[Mapping]) -> list[dict]:
    """Means over triples per (source, lambda) of the Pareto rows (``main`` False, feasible, not ``shortest``)."""
    out = []
    keys = sorted({(r["source"], r["noise_lambda"]) for r in rows if not r["main"] and r["source"] != "shortest"},
                  key=lambda k: (k[0], k[1]))
    for src, lam in keys:
        sel = [r for r in rows if r["source"] == src and r["noise_lambda"] == lam and not r["main"] and r["feasible"]]
        out.append({"source": src, "noise_lambda": lam, "n": len(sel),
                    "time_overhead_pct": _mean(sel, "time_overhead_pct"), "d_exposure_db": _mean(sel, "d_exposure_db"),
                    "d_peak_db": _mean(sel, "d_peak_db"), "time_s": _mean(sel, "time_s"),
                    "exposure_db": _mean(sel, "exposure_db"),
                    "path_changed_fraction": _mean([{"v": float(r["path_changed"])} for r in sel], "v")})
    return out


def at_budget(points: Sequence[Mapping], budgets_pct: Sequence[float] = BUDGETS_PCT) -> dict[str, dict[str, float]]:
    """Per source, the best mean exposure change of any lambda whose mean time overhead fits each budget.

    Compares cost sources at equal time cost instead of equal lambda (a source whose levels sit higher,
    e.g. the distance heuristic, needs a smaller lambda for the same trade-off).  A budget no lambda fits
    gives 0 dB (the shortest path, lambda = 0).

    Returns
    -------
    ``{source: {"<budget>%": d_exposure_db}}``
    """
    out: dict[str, dict[str, float]] = {}
    for src in dict.fromkeys(p["source"] for p in points):
        pts = [p for p in points if p["source"] == src and np.isfinite(p["time_overhead_pct"])
               and np.isfinite(p["d_exposure_db"])]
        out[src] = {f"{b:g}%": float(min([0.0] + [p["d_exposure_db"] for p in pts if p["time_overhead_pct"] <= b]))
                    for b in budgets_pct}
    return out


def _weighted_means(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Means over triples of ``x`` (L, n), NaN (infeasible) left out, under triple weights ``w`` (B, n) -> (B, L)."""
    ok = np.isfinite(x)
    num = w @ np.where(ok, x, 0.0).T
    den = w @ ok.T.astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def _budget_values(d: np.ndarray, t: np.ndarray, w: np.ndarray, budgets_pct: Sequence[float]) -> np.ndarray:
    """:func:`at_budget` of one source under triple weights: (B, len(budgets)) best mean exposure change, dB."""
    md, mt = _weighted_means(d, w), _weighted_means(t, w)
    fin = np.isfinite(md) & np.isfinite(mt)
    out = np.empty((w.shape[0], len(budgets_pct)))
    for k, b in enumerate(budgets_pct):
        cand = np.where(fin & (mt <= b), md, np.inf)
        out[:, k] = np.minimum(0.0, cand.min(axis=1, initial=np.inf))
    return out


def _ci(draws: np.ndarray) -> list[float]:
    """2.5 and 97.5 percentiles of bootstrap draws (NaN when there are none)."""
    draws = draws[np.isfinite(draws)]
    return [float(x) for x in np.percentile(draws, [2.5, 97.5])] if draws.size else [math.nan, math.nan]


def _verdict(lo: float, hi: float, a: str, b: str) -> str:
    """``<a>_quieter`` / ``<b>_quieter`` when the interval of a - b (dB) lies below / above 0, else
    ``not_significant``."""
    return f"{a}_quieter" if hi < 0 else f"{b}_quieter" if lo > 0 else "not_significant"


def budget_comparisons(rows: Sequence[Mapping], budgets_pct: Sequence[float] = BUDGETS_PCT, n_boot: int = N_BOOT,
                       seed: int = 0) -> dict[str, dict[str, dict]]:
    """Every pair of cost sources at every time budget: the difference of their :func:`at_budget` values
    with a 95 % bootstrap interval.

    ``d_exposure_db`` = at_budget(a) - at_budget(b), dB (negative: ``a`` is quieter within that much extra
    time), exactly the difference of the summary's ``at_time_budget`` numbers.  The interval resamples the
    triples (``n_boot`` draws with replacement, the same draw for both sources: paired) and chooses each
    source's best lambda again in every resample, so the choice of lambda is part of the uncertainty.
    Triples of one scene share its listeners and walls, so with few scenes the interval is optimistic.

    Returns
    -------
    ``{"<a>_vs_<b>": {"<budget>%": {"d_exposure_db", "ci95_db": [low, high], "verdict", "n_triples"}}}``;
    ``verdict`` as :func:`_verdict`.
    """
    par = [r for r in rows if not r["main"] and r["source"] != "shortest"]
    triples = sorted({r["triple"] for r in par})
    col = {t: i for i, t in enumerate(triples)}
    sources = list(dict.fromkeys(r["source"] for r in par))
    n = len(triples)
    rng = np.random.default_rng([seed, n])
    w = np.ones((1, n))
    if n_boot > 0 and n > 1:
        w = np.vstack([w, np.stack([np.bincount(rng.integers(0, n, n), minlength=n) for _ in range(n_boot)])])
    values = {}
    for src in sources:
        lams = sorted({r["noise_lambda"] for r in par if r["source"] == src})
        li = {lam: i for i, lam in enumerate(lams)}
        d, t = np.full((len(lams), n), np.nan), np.full((len(lams), n), np.nan)
        for r in par:
            if r["source"] == src and r["feasible"]:
                d[li[r["noise_lambda"]], col[r["triple"]]] = r["d_exposure_db"]
                t[li[r["noise_lambda"]], col[r["triple"]]] = r["time_overhead_pct"]
        values[src] = _budget_values(d, t, w, budgets_pct)
    out: dict[str, dict[str, dict]] = {}
    for i, a in enumerate(sources):
        for b in sources[i + 1:]:
            diff = values[a] - values[b]
            pair = {}
            for k, bud in enumerate(budgets_pct):
                lo, hi = _ci(diff[1:, k]) if len(diff) > 1 else [math.nan, math.nan]
                pair[f"{bud:g}%"] = {"d_exposure_db": float(diff[0, k]), "ci95_db": [lo, hi],
                                     "verdict": _verdict(lo, hi, a, b), "n_triples": n}
            out[f"{a}_vs_{b}"] = pair
    return out


def _paired_ci(values: Sequence[float], n_boot: int, rng: np.random.Generator) -> list[float]:
    """95 % bootstrap interval of the mean of paired per-triple differences."""
    v = np.asarray(values, dtype=np.float64)
    if n_boot <= 0 or v.size < 2:
        return [math.nan, math.nan]
    return _ci(v[rng.integers(0, v.size, (n_boot, v.size))].mean(axis=1))


def summarise(rows: Sequence[Mapping], n_boot: int = N_BOOT, seed: int = 0) -> dict:
    """The averages the report shows: per source at the main lambda, and paired comparisons of sources.

    Returns
    -------
    dict with ``n_triples``, ``shortest`` (mean time, exposure and peak), ``sources`` (per source:
    ``n_feasible``, mean and sd of ``d_exposure_db``, ``d_peak_db``, ``time_overhead_pct``, mean exposure,
    peak and time, the fraction of changed paths, the model error of the predicted exposure, the exposure
    change judged in sample ``insample_d_exposure_db_mean`` and its gap to the judged one,
    ``insample_gap_db_mean`` = in sample - judged, dB: negative where the planning realisation flatters) and
    ``comparisons`` (``<a>_vs_<b>``: mean per-triple difference of judged exposure ``d_exposure_db_mean``
    with its 95 % paired bootstrap interval over triples ``d_exposure_ci95_db`` and ``verdict``
    (:func:`_verdict`), the mean difference of time overhead, the fraction of triples where ``a`` is
    quieter, on triples where both are feasible), ``at_time_budget`` (:func:`at_budget` of the Pareto
    points) and ``budget_comparisons`` (:func:`budget_comparisons`); ``n_boot`` resamples, ``seed``.
    """
    rng = np.random.default_rng([seed, 1])
    shortest = [r for r in rows if r["source"] == "shortest"]
    main = [r for r in rows if r["main"]]
    sources = list(dict.fromkeys(r["source"] for r in main))
    out: dict = {"n_triples": len(shortest),
                 "shortest": {"time_s": _mean(shortest, "time_s"), "length_m": _mean(shortest, "length_m"),
                              "exposure_db": _mean(shortest, "exposure_db"), "peak_db": _mean(shortest, "peak_db")},
                 "sources": {}, "comparisons": {}}
    for src in sources:
        sel = [r for r in main if r["source"] == src]
        ok = [r for r in sel if r["feasible"]]
        err = [{"e": r["predicted_exposure_db"] - r["exposure_db"]} for r in ok]
        gap = [{"g": r["insample_d_exposure_db"] - r["d_exposure_db"]} for r in ok]
        out["sources"][src] = {
            "n": len(sel), "n_feasible": len(ok),
            **{f"{k}_mean": _mean(ok, k) for k in ("d_exposure_db", "d_peak_db", "time_overhead_pct",
                                                   "exposure_db", "peak_db", "time_s", "insample_d_exposure_db")},
            "insample_gap_db_mean": _mean(gap, "g"),
            **{f"{k}_sd": _sd(ok, k) for k in ("d_exposure_db", "d_peak_db", "time_overhead_pct")},
            "path_changed_fraction": _mean([{"v": float(r["path_changed"])} for r in ok], "v"),
            "predicted_minus_judged_exposure_db_mean": _mean(err, "e"),
        }
    for i, a in enumerate(sources):
        for b in sources[i + 1:]:
            ra = {r["triple"]: r for r in main if r["source"] == a and r["feasible"]}
            rb = {r["triple"]: r for r in main if r["source"] == b and r["feasible"]}
            both = sorted(set(ra) & set(rb))
            diff = [{"e": ra[t]["exposure_db"] - rb[t]["exposure_db"],
                     "t": ra[t]["time_overhead_pct"] - rb[t]["time_overhead_pct"],
                     "q": float(ra[t]["exposure_db"] < rb[t]["exposure_db"] - 1e-9),
                     "s": float(abs(ra[t]["exposure_db"] - rb[t]["exposure_db"]) <= 1e-9)} for t in both]
            lo, hi = _paired_ci([x["e"] for x in diff], n_boot, rng)
            out["comparisons"][f"{a}_vs_{b}"] = {
                "n": len(both), "d_exposure_db_mean": _mean(diff, "e"), "d_exposure_ci95_db": [lo, hi],
                "verdict": _verdict(lo, hi, a, b), "d_time_overhead_pct_mean": _mean(diff, "t"),
                f"{a}_quieter_fraction": _mean(diff, "q"), "same_exposure_fraction": _mean(diff, "s")}
    out["at_time_budget"] = at_budget(pareto_points(rows))
    out["budget_comparisons"] = budget_comparisons(rows, n_boot=n_boot, seed=seed)
    out["n_boot"] = n_boot
    return out
