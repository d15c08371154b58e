# rugd_6_sim for a wheeled robot on trails (Jackal, Husky): packed dirt, the surface of the
# synthetic worlds' trails and dirt roads, rides like pavement, so it joins `smooth`; loose sand,
# gravel, grass and mulch stay `rough`. With rugd_6's grouping dirt and the grass beside a trail
# share one group and cost, and no planner can prefer the trail (docs/navigation.md).
# Same six groups in the same order as rugd_6 (costs and palettes unchanged); void ignored.
description: RUGD six groups for the synthetic worlds, packed dirt smooth (void ignored)
dataset: rugd
groups:
  background: [sky, sign]
  smooth: [asphalt, concrete, dirt]
  rough: [sand, grass, gravel, mulch]
  bumpy: [rock, rock-bed]
  forbidden: [water]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bush, bridge, picnic-table]
ignore: [void]
