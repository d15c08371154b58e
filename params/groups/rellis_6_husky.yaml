# RELLIS-3D for a large robot (Husky): mud and rubble are rough ground; five groups.
description: RELLIS-3D for a Husky (bumpy merged into rough, five groups)
dataset: rellis
groups:
  background: [void, sky]
  smooth: [asphalt, concrete]
  rough: [dirt, grass, mud, rubble]
  forbidden: [water, bush, puddle]
  obstacle: [tree, pole, vehicle, object, building, log, person, fence, barrier]
