"""The ground floor of the params model: the error type, the frozen ``_Block`` base of every block, the
number types with their limits, the split names and the settings blocks shared by many stages
(``TaskRunnerParams``, ``SplitCounts``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

SPLITS: tuple[str, ...] = ("train", "val", "test")

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
PositiveInt = Annotated[int, Field(gt=0)]
NonNegInt = Annotated[int, Field(ge=0)]


class ConfigError(ValueError):
    """A params file that cannot be used; the message names the file and the key."""


class _Block(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def _ordered_range(v: tuple[float, float], name: str) -> tuple[float, float]:
    if v[0] > v[1]:
        raise ValueError(f"{name} must be [low, high] with low <= high, got {list(v)}")
    return v


class TaskRunnerParams(_Block):
    """How a Prefect flow fans out its tasks.

    ``kind``: ``sequential`` (one task at a time, in process), ``threads`` (a thread pool of
    ``workers``), ``dask`` (a local Dask cluster of ``workers`` single-threaded processes, or the
    cluster at ``address`` when given).
    """

    kind: Literal["sequential", "threads", "dask"] = "threads"
    workers: PositiveInt = 2
    address: str | None = None
    retries: NonNegInt = 2
    retry_delay_s: NonNegFloat = 1.0


class SplitCounts(_Block):
    """A number per split (``train``/``val``/``test``)."""

    train: NonNegInt
    val: NonNegInt
    test: NonNegInt

    def of(self, split: str) -> int:
        return int(getattr(self, split))
