# Two-finger parallel gripper, 85 mm stroke (Robotiq 2F-85 class).
# TCP frame: y = closing axis, z = approach (palm -> fingertips), x = y cross z. Sizes in metres.
name: parallel_85
description: Two-finger parallel gripper, 85 mm stroke
max_opening: 0.085
min_opening: 0.0
finger:
  size: [0.022, 0.008, 0.045]   # pad width (x), finger thickness (y), finger length (z)
pad_length: 0.018               # contact region at the fingertip, along z
palm:
  size: [0.045, 0.150, 0.040]   # behind the fingers
clearance: 0.004                # extra opening per side while approaching
payload: 2.5                    # kg
