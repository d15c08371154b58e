# RUGD in the reference code's four groups: background / navigable / water / obstacle.
# These names are not the six standard groups, so the palette is given here.
description: RUGD, four groups (reference code)
dataset: rugd
groups:
  background: [void, sky, sign]
  navigable: [dirt, sand, grass, asphalt, gravel, mulch, rock-bed, rock, concrete]
  water: [water]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bush, bridge, picnic-table]
palette:
  background: [0, 0, 0]
  navigable: [0, 128, 0]
  water: [255, 0, 0]
  obstacle: [0, 0, 128]
