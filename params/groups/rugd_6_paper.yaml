# RUGD in six groups as the GA-Nav paper's grouping table lists them: bushes are forbidden
# (a robot should not drive into them), otherwise identical to rugd_6.yaml.
description: RUGD, six groups (paper's table, bush forbidden)
dataset: rugd
groups:
  background: [void, sky, sign]
  smooth: [asphalt, concrete]
  rough: [dirt, sand, grass, gravel, mulch]
  bumpy: [rock, rock-bed]
  forbidden: [water, bush]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bridge, picnic-table]
