"""The committed sample bag: small, complete, and made by the command its README states."""
import json
import shlex
from pathlib import Path

from ganav_core.bags import read_messages, summarize_bag
from ganav_core.bags.io import bag_origin
from ganav_core.cli import build_parser

BAGS = Path(__file__).resolve().parent.parent / "bags"
SAMPLE = BAGS / "sample_trail"


def _readme_command() -> list[str]:
    lines = [line for line in (BAGS / "README.md").read_text().splitlines() if line.startswith("ganav bag make")]
    return shlex.split(lines[0])[1:]


def test_sample_bag_is_small_and_holds_every_topic():
    assert sum(p.stat().st_size for p in SAMPLE.iterdir()) < 5 * 1024 * 1024
    summary = summarize_bag(SAMPLE)
    assert summary.counts == {
        "/camera/image_raw/compressed": 30, "/camera/camera_info": 30, "/lidar/points": 30, "/odom": 150,
        "/goal_pose": 3, "/ganav/groups_gt": 30, "/ganav/classes_gt": 30, "/tf_static": 1,
    }
    widths = [msg.width for _, _, _, msg in read_messages(SAMPLE, ["/lidar/points"])]
    assert min(widths) > 3000


def test_sample_bag_was_made_by_the_readme_command():
    args = build_parser().parse_args(_readme_command())
    origin = bag_origin(SAMPLE)
    assert Path(args.out).name == SAMPLE.name
    assert origin["scenario"] == args.scenario and origin["seed"] == args.seed
    assert origin["duration"] == args.duration and origin["robot"] == args.robot
    assert origin["compressed"] == args.compressed and origin["jpeg_quality"] == args.jpeg_quality
    assert origin["lidar_azimuth_step"] == args.lidar_azimuth_step
    assert json.dumps(origin, sort_keys=True)  # plain JSON, as recorded in metadata.yaml
