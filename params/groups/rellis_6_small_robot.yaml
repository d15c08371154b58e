# RELLIS-3D for a small robot: mud and rubble stop it, so they are forbidden; five groups.
description: RELLIS-3D for a small robot (bumpy forbidden, five groups)
dataset: rellis
groups:
  background: [void, sky]
  smooth: [asphalt, concrete]
  rough: [dirt, grass]
  forbidden: [water, bush, puddle, mud, rubble]
  obstacle: [tree, pole, vehicle, object, building, log, person, fence, barrier]
