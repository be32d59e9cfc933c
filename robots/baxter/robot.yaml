# Rethink Baxter (two 7-DoF arms) from the example-robot-data package (pip extra: robots).
# Format: docs/robots.md. Each arm carries the planner's 85 mm parallel gripper on its hand link; the
# torso and pedestal collision meshes (COLLADA) are replaced by boxes.
name: baxter
description: Rethink Robotics Baxter, two 7-DoF arms (URDF from example-robot-data), head and grippers locked
kind: urdf
urdf:
  package: example-robot-data
  path: robots/baxter_description/urdf/baxter.urdf
  package_root: robots/baxter_description
  srdf: robots/baxter_description/srdf/baxter_manipulation.srdf
# 0.13 m behind the origin: the pedestal's wheeled base reaches 0.42 m in front of the root, so it stops
# 10 mm short of the default table's near edge (x = 0.30); at x = 0 it reached 120 mm into the table
base: {xyz: [-0.13, 0, 0.93], rpy: [0, 0, 0]}
arms:
  left:
    base: base
    tip: left_hand_link
    tcp: {xyz: [0, 0, 0.10], rpy: [0, 0, 0]}
    gripper: parallel_85
    home: [-0.785, -0.55, 0.0, 1.28, 0.0, 0.26, 0.0]
    collision_links: [left_upper_shoulder, left_lower_shoulder, left_upper_elbow, left_upper_elbow_visual,
                      left_lower_elbow, left_upper_forearm, left_upper_forearm_visual, left_lower_forearm,
                      left_wrist, left_hand_link]
  right:
    base: base
    tip: right_hand_link
    tcp: {xyz: [0, 0, 0.10], rpy: [0, 0, 0]}
    gripper: parallel_85
    home: [0.785, -0.55, 0.0, 1.28, 0.0, 0.26, 0.0]
    collision_links: [right_upper_shoulder, right_lower_shoulder, right_upper_elbow, right_upper_elbow_visual,
                      right_lower_elbow, right_upper_forearm, right_upper_forearm_visual, right_lower_forearm,
                      right_wrist, right_hand_link]
body_links: [torso, pedestal, collision_head_link_1, collision_head_link_2]
shapes:
  torso:
    - {shape: box, size: [0.40, 0.28, 0.94], pose: {xyz: [-0.01, 0, 0.407]}}
  pedestal:                 # a column on a low wheeled base (the mesh's bounds are the base's)
    - {shape: box, size: [0.30, 0.30, 0.86], pose: {xyz: [-0.04, 0, -0.493]}}
    - {shape: box, size: [0.92, 0.83, 0.15], pose: {xyz: [-0.04, 0, -0.849]}}
