# RUGD for a large robot (Clearpath Husky): rocks and rock-beds are just rough ground, so the
# bumpy group goes away and the grouping has five groups (ids follow the order below).
description: RUGD for a Husky (bumpy merged into rough, five groups)
dataset: rugd
groups:
  background: [void, sky, sign]
  smooth: [asphalt, concrete]
  rough: [dirt, sand, grass, gravel, mulch, rock, rock-bed]
  forbidden: [water]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bush, bridge, picnic-table]
