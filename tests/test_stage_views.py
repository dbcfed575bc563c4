"""Robot positions that need a panorama, with and without reciprocity (swapped samples)."""

import pyarrow as pa

from anavi.schemas import POSES
from anavi.stages import robot_positions


def _poses():
    rows = []
    for pose in range(2):
        for k in range(3):
            rows.append(dict(
                sample_id=f"s-p{pose:05d}-l{k:02d}", scene_id="s", split="train", pose_id=f"s-p{pose:05d}",
                centre_index=0, source_x=1.0 + pose, source_y=1.0, source_z=0.3, listener_x=3.0 + k,
                listener_y=2.0, listener_z=1.6, camera_z=1.5, source_floor_z=0.0, listener_floor_z=0.1,
                source_row=0, source_col=0, listener_row=0, listener_col=0, component_id=0, distance_m=1.0,
                direction_deg=0.0, height_diff_m=1.3, geodesic_m=1.0, line_of_sight=True, source_room_id=0,
                listener_room_id=0, same_room=True))
    return pa.Table.from_pylist(rows, schema=POSES)


def test_one_camera_per_pose():
    cams = robot_positions(_poses(), camera_height_m=1.5, reciprocity=False)
    assert [c["pose_id"] for c in cams] == ["s-p00000", "s-p00001"]
    assert cams[1]["camera_x"] == 2.0 and cams[1]["camera_z"] == 1.5


def test_reciprocity_adds_a_camera_at_every_listener():
    cams = {c["pose_id"]: c for c in robot_positions(_poses(), camera_height_m=1.5, reciprocity=True)}
    assert len(cams) == 2 + 6
    swap = cams["s-p00001-l02-swap"]
    assert (swap["camera_x"], swap["camera_y"]) == (5.0, 2.0)
    assert swap["camera_z"] == 0.1 + 1.5  # the listener's floor + the camera height
