"""What the report is made of: :class:`ReportInputs`, the pipeline's outputs already read (by
``anavi.stages.report``), the one argument of :func:`anavi.report.build.build_report` and of every section."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["ReportInputs"]


@dataclass
class ReportInputs:
    """What the report is made of (every field read from a stage's outputs by ``anavi.stages.report``).

    Attributes
    ----------
    metrics : ``data/evaluate/evaluation.json`` (every metric; ``metrics.json`` is its compact part)
    figures : evaluate figures, name (``eps_accuracy``, ``distance_vs_db``, ``ablations``,
        ``label_histogram``, ...) -> PNG bytes
    train : run name -> ``data/train/<run>/summary.json``
    training_curves : PNG of the validation curves (or None)
    maps : the ``maps`` entry of ``evaluation.json`` (or None: not run)
    map_figures : file name -> PNG bytes of ``data/evaluate/maps/*.png``
    recordings : rows of ``data/recordings/recordings.parquet`` (None: not run)
    recordings_comparison : rows of the measured-vs-predicted table (None: absent)
    action_profiles : rows of the action-profiles table (None: absent)
    reference_table : rows of the paper's apartment table recomputed (None: unavailable)
    plan : ``data/plan/summary.json`` (None: not run)
    plan_figures : file name -> PNG bytes of ``data/plan/*.png``
    labels : ``data/labels/summary.json`` (fidelity per split, calibration, measured noise; None: absent)
    pretrain : ``data/pretrain/summary.json`` (None: absent); pretrain_picture: its ``predictions.png``
    specs : run name -> the model's spec as the evaluate stage read it from the checkpoint
        (``data/evaluate/summary.json``; the train summary's ``spec`` wins where both exist)
    ablations : ``data/ablations/evaluate/evaluation.json`` of ``make ablations`` (None: not run)
    params : block name -> the block as plain data (what produced the outputs)
    code : ``{"anavi", "source_sha256", "lock_sha256"}``: the version, a digest of the package's source files
        and one of the environment's lock file
    """

    metrics: dict[str, Any]
    figures: dict[str, bytes] = field(default_factory=dict)
    train: dict[str, dict[str, Any]] = field(default_factory=dict)
    training_curves: bytes | None = None
    maps: dict[str, Any] | None = None
    map_figures: dict[str, bytes] = field(default_factory=dict)
    recordings: list[dict[str, Any]] | None = None
    recordings_comparison: list[dict[str, Any]] | None = None
    action_profiles: list[dict[str, Any]] | None = None
    reference_table: list[dict[str, Any]] | None = None
    plan: dict[str, Any] | None = None
    plan_figures: dict[str, bytes] = field(default_factory=dict)
    labels: dict[str, Any] | None = None
    pretrain: dict[str, Any] | None = None
    pretrain_picture: bytes | None = None
    specs: dict[str, dict[str, Any]] = field(default_factory=dict)
    ablations: dict[str, Any] | None = None
    params: dict[str, Any] = field(default_factory=dict)
    code: dict[str, Any] = field(default_factory=dict)

    def spec(self, run: str) -> dict[str, Any] | None:
        """The spec of ``run``: its train summary's, else the evaluate stage's; None when neither has it."""
        return (self.train.get(run) or {}).get("spec") or self.specs.get(run)
