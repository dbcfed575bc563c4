"""The manifest: columns, directions, paths, per-row errors."""

from __future__ import annotations

import math
from dataclasses import fields

import pytest

from anavi.recordings import ManifestError, ManifestRow, parse_direction, read_manifest
from anavi.schemas import MANIFEST_REQUIRED_COLUMNS, RECORDINGS, RECORDINGS_MANIFEST

HEADER = ",".join(MANIFEST_REQUIRED_COLUMNS)
GOOD = "a.wav,s1,listener,stretch,move_forward,fast,1,1m N,yes,no,phone,none"


def write(tmp_path, lines, extra_cols=""):
    path = tmp_path / "manifest.csv"
    path.write_text("\n".join([HEADER + extra_cols, *lines]) + "\n")
    return path


@pytest.mark.parametrize("text, deg, dx, dy, dist", [
    ("1m-south-1m-east", 315.0, 1.0, -1.0, math.sqrt(2)),
    ("0.5m S", 270.0, 0.0, -0.5, 0.5),
    ("1m N", 90.0, 0.0, 1.0, 1.0),
    ("5m W", 180.0, -5.0, 0.0, 5.0),
    ("2m-north-2m-west", 135.0, -2.0, 2.0, math.sqrt(8)),
    ("3m east", 0.0, 3.0, 0.0, 3.0),
    ("1.5 m NE", 45.0, 1.5 / math.sqrt(2), 1.5 / math.sqrt(2), 1.5),
    ("2m_north_west", 135.0, -math.sqrt(2), math.sqrt(2), 2.0),
    ("1m-south-east", 315.0, math.sqrt(0.5), -math.sqrt(0.5), 1.0),
])
def test_compass_phrases(text, deg, dx, dy, dist):
    d, x, y, r = parse_direction(text)
    assert (d, x, y, r) == pytest.approx((deg, dx, dy, dist), abs=1e-9)


def test_degrees_origin_and_directions_without_distance():
    assert parse_direction("90", 2.0) == pytest.approx((90.0, 0.0, 2.0, 2.0), abs=1e-9)
    assert parse_direction("-90deg", 1.0)[0] == pytest.approx(270.0)
    assert parse_direction("north-east", 2.0) == pytest.approx((45.0, math.sqrt(2), math.sqrt(2), 2.0), abs=1e-9)
    for origin in ("origin", "0m, origin", "0m", "", "0.0 m origin"):
        assert parse_direction(origin) == (None, 0.0, 0.0, 0.0)
    assert parse_direction("1m N", 1.02)[3] == pytest.approx(1.0)  # within 5 cm + 5 %


@pytest.mark.parametrize("text, dist, message", [
    ("sideways", None, "unparsable direction"),
    ("1m-northx", None, "unparsable direction"),
    ("1m north and then 2", None, "unparsable direction"),
    ("north 2m west", None, "mixes legs with and without distances"),
    ("north", None, "has no distance"),
    ("90", None, "distance_m is needed"),
    ("2m W", 3.0, "is 2.00 m from the robot but distance_m is 3"),
    ("origin", 2.0, "is the origin but distance_m is 2"),
    ("north south", 1.0, "no net direction"),
    ("1m N-1m S", None, "adds up to the origin"),
])
def test_bad_directions(text, dist, message):
    with pytest.raises(ValueError, match=message):
        parse_direction(text, dist)


def test_missing_column_refuses_the_manifest_naming_it(tmp_path):
    cols = [c for c in MANIFEST_REQUIRED_COLUMNS if c != "robot"]
    path = tmp_path / "m.csv"
    path.write_text(",".join(cols) + "\n")
    with pytest.raises(ManifestError, match=r"m\.csv: missing column 'robot'"):
        read_manifest(path)
    path.write_text(HEADER + ",colour\n")
    with pytest.raises(ManifestError, match="unknown column 'colour'"):
        read_manifest(path)
    with pytest.raises(ManifestError, match="manifest not found"):
        read_manifest(tmp_path / "none.csv")
    (tmp_path / "empty.csv").write_text("# nothing\n")
    with pytest.raises(ManifestError, match="empty"):
        read_manifest(tmp_path / "empty.csv")


def test_rows_parse_and_bad_rows_keep_an_error_naming_their_line(tmp_path):
    (tmp_path / "sub").mkdir()
    path = write(tmp_path, [
        "# a comment line",
        GOOD,
        "b.wav,s1,listener,stretch,move_forward,fast,,sideways,yes,no,phone,offset",
        "../c.wav,s1,source,go2,run,fast,0,origin,,,phone,none",
        "/etc/passwd,s1,source,go2,run,fast,0,origin,,,phone,none",
        "sub/d.wav,s1,robot,go2,run,fast,0,origin,,,phone,none",
        "e.wav,s1,source,go2,run,fast,0,origin,,,phone,magic",
        "f.wav,s1,source,go2,run,fast,0,origin,maybe,,phone,none",
        "g.wav,s1,source,go2,run,fast,0,origin,,,phone,tone",
        "a.wav,s1,source,go2,run,fast,0,origin,,,phone,none",
        "h.wav,s1,listener,go2,run,fast,0,origin,,,phone,none",
        "i.wav,s1,source,go2,run,fast,x,origin,,,phone,none",
    ])
    m = read_manifest(path)
    assert m.root == tmp_path
    by_line = {r.line: r for r in m.rows}
    good = by_line[3]
    assert good.error is None and good.recording_id == "a" and good.direction_deg == pytest.approx(90.0)
    assert (good.offset_x_m, good.offset_y_m, good.line_of_sight, good.outside_room) == (pytest.approx(0.0), 1.0,
                                                                                        True, False)
    expect = {
        4: "line 4 (b): unparsable direction 'sideways'",
        5: "line 5 (c): file '../c.wav' lies outside the data folder",
        6: "line 6 (passwd): file '/etc/passwd' lies outside the data folder",
        7: "line 7 (d): role 'robot' must be one of source, listener",
        8: "line 8 (e): calibration 'magic' must be one of tone, offset, none",
        9: "line 9 (f): line_of_sight 'maybe' is not yes/no",
        10: "line 10 (g): calibration tone needs calibration_file",
        11: "line 11 (a): recording_id repeats line 3",
        12: "line 12 (h): a listener recording needs a direction",
        13: "line 13 (i): distance_m 'x' is not a number",
    }
    assert (by_line[4].robot, by_line[4].direction) == ("stretch", "sideways")  # error rows keep their text
    for line, msg in expect.items():
        assert by_line[line].error is not None and by_line[line].error.startswith(msg), by_line[line].error


def test_tone_offset_columns_and_optional_columns(tmp_path):
    extra = ",recording_id,calibration_file,calibration_level_db,calibration_offset_db,trim_start_s,trim_end_s,panorama"
    path = write(tmp_path, [
        "a.wav,s,source,go2,run,fast,0,origin,,,p,tone,a1,cal.wav,94,,1.0,2.5,",
        "b.wav,s,listener,go2,run,fast,,2m-west,,,p,offset,b1,,,114,,,pano.png",
        "c.wav,s,listener,go2,run,fast,,2m-west,,,p,tone,c1,../cal.wav,94,,,,",
        "d.wav,s,listener,go2,run,fast,,2m-west,,,p,tone,d1,cal.wav,,,,,",
        "e.wav,s,listener,go2,run,fast,,2m-west,,,p,offset,e1,,,,,,",
        "f.wav,s,listener,go2,run,fast,,2m-west,,,p,none,f/1,,,,,,",
    ], extra)
    rows = read_manifest(path).rows
    a, b = rows[0], rows[1]
    assert (a.calibration_file, a.calibration_level_db, a.calibration_hz, a.trim_start_s, a.trim_end_s) == (
        "cal.wav", 94.0, 1000.0, 1.0, 2.5)
    assert (b.calibration_offset_db, b.panorama, b.distance_m, b.direction_deg) == (114.0, "pano.png", 2.0, 180.0)
    assert "calibration_file '../cal.wav' lies outside" in rows[2].error
    assert "needs calibration_level_db" in rows[3].error
    assert "needs calibration_offset_db" in rows[4].error
    assert "recording_id 'f/1' must be" in rows[5].error


def test_synthetic_column(tmp_path):
    path = write(tmp_path, [
        "a.wav,s,source,go2,run,fast,0,origin,,,p,none,yes",
        "b.wav,s,source,go2,run,fast,0,origin,,,p,none,",
        "c.wav,s,source,go2,run,fast,0,origin,,,p,none,perhaps",
        "d.wav,s,source,go2,run,fast,0,magic,,,p,none,yes",
    ], ",synthetic")
    a, b, c, d = read_manifest(path).rows
    assert a.synthetic and a.error is None
    assert not b.synthetic and b.error is None  # empty: a real recording
    assert c.error.startswith("line 4 (c): synthetic 'perhaps' is not yes/no")
    assert d.synthetic and d.error is not None  # an error row still says what it was


def test_row_fields_are_the_schema_columns():
    assert {f.name for f in fields(ManifestRow)} - {"error"} == set(RECORDINGS_MANIFEST.names)
    assert set(MANIFEST_REQUIRED_COLUMNS) <= set(RECORDINGS_MANIFEST.names)
    assert set(RECORDINGS_MANIFEST.names) - {"trim_start_s", "trim_end_s"} <= set(RECORDINGS.names)
