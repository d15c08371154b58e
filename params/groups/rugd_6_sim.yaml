# The six groups of rugd_6, for the synthetic worlds (`ganav sim dataset` writes RUGD colour labels):
# there, void marks pixels where nothing is defined (ground beyond the map's edge), so it is ignored
# instead of counted as background. Same group names and order as rugd_6; every other class alike.
description: RUGD six groups for the synthetic worlds (void ignored)
dataset: rugd
groups:
  background: [sky, sign]
  smooth: [asphalt, concrete]
  rough: [dirt, sand, grass, gravel, mulch]
  bumpy: [rock, rock-bed]
  forbidden: [water]
  obstacle: [tree, pole, vehicle, container/generic-object, building, log, bicycle, person,
             fence, bush, bridge, picnic-table]
ignore: [void]
