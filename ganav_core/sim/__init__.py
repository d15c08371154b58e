"""Synthetic off-road worlds: terrain, obstacles, camera and LiDAR simulation, robot motion, expert.

    world = make_world("trail", seed=3)
    session = SimSession(world, load_robot("jackal"))
    rgb, class_ids = session.camera_frame()      # uint8 HxWx3, uint8 HxW (RUGD ids, 255 void)
    points = session.lidar_scan()                # (N, 5) float32 x, y, z, intensity, ring

Names load on first use, so `import ganav_core.sim.world` stays light (the CLI needs only names).
"""
import importlib

_EXPORTS = {
    "camera": ("CAMERA_FRAME", "CameraIntrinsics", "CameraRenderer", "base_to_optical", "camera_intrinsics",
               "camera_pose"),
    "expert": ("ExpertConfig", "FollowerConfig", "PathFollower", "cost_grid", "expert_route", "path_length"),
    "frames": ("BASE_FOOTPRINT", "StaticTransform", "camera_body_frame", "static_transforms"),
    "lens": ("LensResampler", "undistort_pixels"),
    "lidar": ("LIDAR_FRAME", "Lidar", "base_to_lidar", "beam_elevations", "lidar_pose"),
    "robot": ("Odometry", "OdometryNoise", "RobotSimulator", "SimEvent", "terrain_attitude"),
    "scenarios": ("make_world",),
    "session": ("SimSession",),
    "transforms": ("Pose2D", "Pose3D", "raised"),
    "world": ("SCENARIOS", "OBSTACLE_KINDS", "Look", "Obstacles", "World", "groups_from_classes"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
