# RUGD in the six terrain groups, as the GA-Nav reference code groups them.
# Group ids follow the order below (0 = background ... 5 = obstacle); keep it so checkpoints compare.
# Void pixels (black in the colour labels) count as background, as in the reference code.
# Bush is an obstacle here; rugd_6_paper.yaml follows the paper's table (bush forbidden).
description: RUGD, six groups (reference code)
dataset: rugd
groups:
  background: [void, sky, sign]
  smooth: [asphalt, concrete]
  rough: [dirt, sand, grass, gravel, mulch]
  bumpy: [rock, rock-bed]
  forbidden: [water]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bush, bridge, picnic-table]
# palette: the standard colours of the six groups (background black, smooth green, rough yellow,
# bumpy orange, forbidden red, obstacle navy). Override per group with e.g. `smooth: [0, 200, 0]`.
