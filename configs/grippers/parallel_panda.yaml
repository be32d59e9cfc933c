# Franka Hand: 80 mm stroke, short fingers. Sizes in metres.
name: parallel_panda
description: Franka Hand parallel gripper, 80 mm stroke
max_opening: 0.08
min_opening: 0.0
finger:
  size: [0.018, 0.010, 0.042]
pad_length: 0.018
palm:
  size: [0.060, 0.200, 0.050]
clearance: 0.003
payload: 3.0
