"""The Prefect cache keys of the chunked stages (``rir``, ``views``) carry the cached result's format.

Prefect's result store (``.prefect/storage``) outlives code upgrades.  A chunk result cached by code
whose result had another shape (a bare table before ``SimulatedChunk``, another schema) must get
another key, or the new code is handed an object it misreads.
"""

from __future__ import annotations

import dataclasses

import pyarrow as pa
import pytest

from anavi.config import RirParams, ViewsParams
from anavi.schemas import RIR, VIEWS
from anavi.stages import rir as rir_stage
from anavi.stages import views as views_stage
from anavi.stages.common import result_format

RIR_CHUNK = rir_stage.RirChunk("home_0001", "train", 0, "scene.glb", "ab" * 32,
                               ((("pose_id", "p0"), ("x", 1.0)),), fidelity="cheap")
VIEWS_CHUNK = views_stage.ViewsChunk("home_0001", "train", 0, "scene.glb", "ab" * 32, "layout.json",
                                     ((("pose_id", "p0"), ("camera_x", 1.0)),))


@dataclasses.dataclass(frozen=True)
class _OlderResult:  # what a chunk result looked like before its timings were added
    table: pa.Table


def test_result_format_follows_the_result_type_and_its_schema():
    assert result_format(rir_stage.SimulatedChunk, RIR) == result_format(rir_stage.SimulatedChunk, RIR)
    assert result_format(rir_stage.SimulatedChunk, RIR) != result_format(None, RIR)
    assert result_format(rir_stage.SimulatedChunk, RIR) != result_format(_OlderResult, RIR)
    assert result_format(None, RIR) != result_format(None, RIR.append(pa.field("extra", pa.int8())))
    # the units and meanings of the columns (field metadata) are not the format: rewording one keeps the key
    bare = pa.schema([f.remove_metadata() for f in RIR], metadata=RIR.metadata)
    assert result_format(rir_stage.SimulatedChunk, bare) == result_format(rir_stage.SimulatedChunk, RIR)


def test_rir_key_changes_with_the_result_fields(monkeypatch):
    key = rir_stage.rir_unit_key(RIR_CHUNK, RirParams())
    assert key.startswith("rir-home_0001-label-0-")
    assert rir_stage.rir_unit_key(RIR_CHUNK, RirParams()) == key  # stable
    monkeypatch.setattr(rir_stage, "SimulatedChunk", _OlderResult)
    assert rir_stage.rir_unit_key(RIR_CHUNK, RirParams()) != key


def test_rir_key_changes_with_the_rir_schema(monkeypatch):
    key = rir_stage.rir_unit_key(RIR_CHUNK, RirParams())
    monkeypatch.setattr(rir_stage, "RIR", RIR.remove(RIR.get_field_index("ir_scale")))
    assert rir_stage.rir_unit_key(RIR_CHUNK, RirParams()) != key


@pytest.mark.parametrize("schema", [VIEWS.remove(0), VIEWS.append(pa.field("extra", pa.int8()))])
def test_views_key_changes_with_the_views_schema(monkeypatch, schema):
    key = views_stage.views_unit_key(VIEWS_CHUNK, ViewsParams())
    assert key.startswith("views-home_0001-0-")
    monkeypatch.setattr(views_stage, "VIEWS", schema)
    assert views_stage.views_unit_key(VIEWS_CHUNK, ViewsParams()) != key
