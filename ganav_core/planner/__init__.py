"""TERP-style planner: least-cost path over the costmap and a dynamic-window velocity controller.

    from ganav_core.planner import Navigator, NavigatorState, load_planner_config, plan_path, prepare_grid
"""
from .config import ControllerConfig, PlannerConfig, SearchConfig, load_planner_config
from .costs import PlanningGrid, blocking_radius, disk_kernel, inscribed_radius, prepare_grid
from .dwa import Command, DwaController
from .navigator import NavCommand, Navigator
from .search import Plan, least_cost_cells, plan_path
from .smoothing import smooth_path
from .states import ControllerStatus, NavigatorState, PlanStatus

__all__ = ["Command", "ControllerConfig", "ControllerStatus", "DwaController", "NavCommand", "Navigator",
           "NavigatorState", "Plan", "PlanStatus", "PlannerConfig", "PlanningGrid", "SearchConfig", "blocking_radius",
           "disk_kernel", "inscribed_radius", "least_cost_cells", "load_planner_config", "plan_path", "prepare_grid",
           "smooth_path"]
