# RUGD for a small robot: rocks, rock-beds and bushes stop it, so they are forbidden and the
# bumpy group goes away (five groups, ids follow the order below).
description: RUGD for a small robot (bumpy and bush forbidden, five groups)
dataset: rugd
groups:
  background: [void, sky, sign]
  smooth: [asphalt, concrete]
  rough: [dirt, sand, grass, gravel, mulch]
  forbidden: [water, rock, rock-bed, bush]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bridge, picnic-table]
