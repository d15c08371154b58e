"""Terrain groups, dataset class tables and robot-specific groupings."""
from .grouping import (  # noqa: F401
    DATASET_CLASSES,
    RUGD_VOID_ID,
    STANDARD_PALETTE,
    Grouping,
    build_grouping,
    colorize,
    grouping_names,
    load_grouping,
    overlay,
)
from .tables import (  # noqa: F401
    GROUP_NAMES,
    GROUPS,
    IGNORE_INDEX,
    RELLIS_6_GROUPS,
    RELLIS_CLASSES,
    RUGD_4_GROUP_NAMES,
    RUGD_4_GROUPS,
    RUGD_6_GROUPS,
    RUGD_CLASS_ID,
    RUGD_CLASSES,
    RUGD_VOID_RGB,
    DatasetClass,
    TerrainGroup,
)
