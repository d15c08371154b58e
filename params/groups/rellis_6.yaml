# RELLIS-3D in the six terrain groups, as the GA-Nav reference code groups them.
# Label ids that RELLIS-3D leaves unused count as void (background here).
description: RELLIS-3D, six groups (reference code)
dataset: rellis
groups:
  background: [void, sky]
  smooth: [asphalt, concrete]
  rough: [dirt, grass]
  bumpy: [mud, rubble]
  forbidden: [water, bush, puddle]
  obstacle: [tree, pole, vehicle, object, building, log, person, fence, barrier]
