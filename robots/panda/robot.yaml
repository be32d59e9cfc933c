# Franka Emika Panda (single 7-DoF arm) from the example-robot-data package (pip extra: robots).
# Format: docs/robots.md. The TCP sits between the Franka Hand's pads (panda_hand_tcp), closing along y.
name: panda
description: Franka Emika Panda, 7-DoF arm with the Franka Hand (URDF from example-robot-data)
kind: urdf
urdf:
  package: example-robot-data
  path: robots/panda_description/urdf/panda.urdf
  package_root: robots/panda_description
  srdf: robots/panda_description/srdf/panda.srdf
base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
lock: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
arms:
  arm:
    base: panda_link0
    tip: panda_link8
    tcp: {xyz: [0, 0, 0.1034], rpy: [0, 0, -0.7853981634]}
    gripper: parallel_panda
    home: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
    acceleration: 10.0
    collision_links: [panda_link1, panda_link2, panda_link3, panda_link4, panda_link5, panda_link6, panda_link7]
body_links: [panda_link0]
