"""The paper's real-world tables ship as data and their arithmetic is reproduced from them."""

from __future__ import annotations

import numpy as np
import pytest

from anavi.recordings.reference import paper_table, reproduce_apartment_table, reproduce_house_table


def test_the_papers_linear_approximation_reproduces_its_table():
    t = reproduce_apartment_table()
    first = t[t.position == "0.5m S"].iloc[0]
    assert first.predicted_normalised * first.stretch_source_db == pytest.approx(51.68, abs=1e-9)  # 0.68 x 76
    assert first.stretch_pred_db == 51.68 and first.go2_pred_db == 66.64
    for robot in ("stretch", "go2"):
        np.testing.assert_allclose(t[f"{robot}_pred_db"], t[f"{robot}_pred_db_printed"], atol=0.005)
        np.testing.assert_allclose(t[f"{robot}_error_db"], t[f"{robot}_error_db_printed"], atol=0.005)
    # the printed normalised values are max dB / 128 truncated to two decimals
    np.testing.assert_allclose(np.floor(t.normalised_untruncated * 100) / 100, t.predicted_normalised)
    assert first.stretch_physical_db == pytest.approx(76 + 87.9 - 120)


def test_tables_parse_positions_and_flags():
    a = paper_table("apartment")
    assert list(a.distance_m) == [0.0, 0.5, 1.0, 5.0] and np.isnan(a.direction_deg[0])
    h = reproduce_house_table()
    assert len(h) == 8 and h.line_of_sight.sum() == 6 and h.outside_room.sum() == 4
    row = h[h.position == "1m-south-1m-east"].iloc[0]
    assert (row.offset_x_m, row.offset_y_m, row.direction_deg) == pytest.approx((1.0, -1.0, 315.0))
    assert row.stretch_real_db == 49.7 and row.go2_real_db == 66.1
    assert (h.go2_minus_stretch_db > 14).all()
    with pytest.raises(KeyError, match="unknown table"):
        paper_table("office")
