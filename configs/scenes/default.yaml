# The default scene: the humanoid at a table with library objects, a person standing across from it.
# World frame: floor, x from the robot towards the person, z up. Format: docs/scenes.md.
name: default
description: Humanoid at a kitchen table; a right-handed person stands across the table
robot:
  name: humanoid
  base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
table:
  center: [0.55, 0.0]     # top centre on the floor plane [m]; top spans x 0.30-0.80
  size: [0.5, 1.2]
  height: 0.72
obstacles:
  - {name: fruit_bowl, box: [0.22, 0.22, 0.09], pose: {xyz: [0.66, 0.42, 0.765]}}
objects:
  - {object: mug, xy: [0.42, 0.28], yaw: 3.1416}
  - {object: kitchen_knife, xy: [0.44, -0.05], yaw: 1.5708}
  - {object: scissors, xy: [0.42, -0.32], yaw: 1.5708}
  - {object: book, xy: [0.62, 0.12], yaw: 0.0}
  - {object: bottle, xy: [0.62, -0.22]}
  - {object: hammer, xy: [0.40, 0.10], yaw: 1.5708}
human:
  position: [1.0, 0.0]    # feet [m]
  facing: 180             # deg: towards the robot (-x)
  height: 1.75
  handedness: right
