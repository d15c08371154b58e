"""The GA-Nav costmap: group masks projected onto the ground, LiDAR elevation cost, their fusion,
in a rolling robot-centred window in the odom frame (nav_msgs/OccupancyGrid semantics)."""
from .config import DEFAULT_GROUP_COSTS, CostmapConfig, TerrainCosts  # noqa: F401
from .elevation import PointFilter, ScanSummary, TerrainTerms, filter_points, terrain_cost, terrain_terms  # noqa: F401
from .fusion import fuse  # noqa: F401
from .poses import (  # noqa: F401
                    CLEARED,
                    CLOCK,
                    DROPPED_OUTCOMES,
                    INTEGRATE,
                    NO_POSE,
                    REPLACED,
                    Decision,
                    PoseBuffer,
                    PoseLookup,
                    SensorAssociator,
)
from .rolling import LAYER_NAMES, Costmap, InputRejected  # noqa: F401
from .semantic import NOT_SEEN, SemanticProjector  # noqa: F401
from .window import RollingWindow, WindowGeometry, centred_origin, shift_array  # noqa: F401
