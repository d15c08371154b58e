"""segmentation_node (the shipped checkpoint) feeding costmap_node over DDS: the pond in view ends up
lethal and the walkway near zero, from camera images alone for the semantic part."""
import cv2
import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_helpers import node_process, pin_domain, unique_domain, wait_for_line
from test_costmap_node import CONCRETE, PARAMS_FILE, WATER, _classes_of_cells, _walkway_bag

from ganav_core.bags.io import read_messages
from ganav_ros.nav_conversions import occupancy_grid_to_cost_grid
from ganav_ros.replay import replay


def test_camera_to_costmap_through_both_nodes(tmp_path, monkeypatch):
    # JPEG frames: bursts of raw 922 kB frames lose most of them inside DDS on a loaded 2-core host
    # (docs/benchmarks.md), which would test the transport, not the two nodes.
    world, pose = _walkway_bag(tmp_path / "walkway", seconds=3.0, images=True, compressed=True)
    domain = unique_domain()
    pin_domain(monkeypatch, domain)
    seg = node_process("ganav_ros.segmentation_node", {"threads": 1, "compressed": True}, domain)
    cost = node_process("ganav_ros.costmap_node", {}, domain, ["--ros-args", "--params-file", str(PARAMS_FILE)])
    with seg as seg_proc, cost as cost_proc:
        wait_for_line(seg_proc, "ready:")
        wait_for_line(cost_proc, "ready:")
        # Quarter speed: one thread segments the checkpoint's 480 x 640 input at ~4 frames/s here.
        replay(tmp_path / "walkway", rate=0.25, topics=["/camera/image_raw/compressed", "/camera/camera_info",
                                                        "/lidar/points", "/odom"],
               record=tmp_path / "rec", record_topics=["/ganav/costmap", "/ganav/groups"], progress=False,
               settle=2.0, wait=10.0)
    masks = list(read_messages(tmp_path / "rec", ["/ganav/groups"]))
    grids = [msg for _, _, _, msg in read_messages(tmp_path / "rec", ["/ganav/costmap"])]
    assert len(masks) >= 10 and grids
    grid = occupancy_grid_to_cost_grid(grids[-1])
    classes, x, y = _classes_of_cells(world, grid)
    known = grid.data >= 0
    distance = np.hypot(x - pose.x, y - pose.y)
    inner = cv2.erode((classes == WATER).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & known
    near_water = inner & (distance < 7.0)
    assert near_water.sum() > 300
    assert (grid.data[near_water] == 100).mean() > 0.8
    walkway = (classes == CONCRETE) & known & (distance < 6.0)
    assert walkway.sum() > 100 and np.median(grid.data[walkway]) <= 10
