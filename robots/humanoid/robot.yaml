# Default robot: dual-arm humanoid defined by DH tables (format: docs/robots.md).
# Root frame: on the floor under the torso, x forward, y left, z up. Radians, metres.
name: humanoid
description: 'Dual-arm home-service humanoid (after the paper''s IDRO): two 7-DoF arms given by standard DH tables,
  human-like reach (0.30 m upper arm, 0.28 m forearm, 0.14 m hand to TCP), on a fixed torso and base.'
kind: dh
base:
  xyz: [0, 0, 0]
  rpy: [0, 0, 0]
body:
  base:
  - shape: box
    size: [0.40, 0.30, 0.8]
    pose:
      xyz: [-0.02, 0, 0.4]
  torso:
  - shape: box
    size: [0.24, 0.24, 0.45]
    pose:
      xyz: [0, 0, 1.025]
  head:
  - shape: sphere
    radius: 0.11
    pose:
      xyz: [0, 0, 1.40]
arms:
  left:
    gripper: parallel_85
    home: [0.0, -0.4, 0.0, -2.0, 0.0, -0.1, 0.0]   # hands in front of the waist, fingers forward
    mount:
      xyz: [0.0, 0.24, 1.2]
      rpy: [3.1415926536, 0.0, 0.0]
    convention: standard
    dh:
    - {a: 0.0, alpha: -1.5707963268, d: 0, theta: 0.0, lower: -2.96706, upper: 2.96706, velocity: 1.7, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: 1.5707963268, d: 0, theta: 0.0, lower: -2.094395, upper: 2.094395, velocity: 1.7, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: 1.5707963268, d: 0.3, theta: 0.0, lower: -2.96706, upper: 2.96706, velocity: 1.9, acceleration: 8.0,
      radius: 0.05}
    - {a: 0.0, alpha: -1.5707963268, d: 0, theta: 0.0, lower: -2.617994, upper: 2.617994, velocity: 2.2, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: -1.5707963268, d: 0.28, theta: 0.0, lower: -2.96706, upper: 2.96706, velocity: 2.4, acceleration: 8.0,
      radius: 0.045}
    - {a: 0.0, alpha: 1.5707963268, d: 0, theta: 0.0, lower: -2.094395, upper: 2.094395, velocity: 3.1, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: 0, d: 0, theta: 0.0, lower: -3.054326, upper: 3.054326, velocity: 3.1, acceleration: 8.0,
      radius: 0}
    tcp:
      xyz: [0.0, 0.0, 0.14]
      rpy: [0.0, 0.0, 0.0]
    hand:
    - shape: capsule
      radius: 0.035
      length: 0.03
      pose:
        xyz: [0, 0, 0.035]
  right:
    gripper: parallel_85
    home: [0.0, -0.4, 0.0, -2.0, 0.0, -0.1, 0.0]
    mount:
      xyz: [0.0, -0.24, 1.2]
      rpy: [3.1415926536, 0.0, 0.0]
    convention: standard
    dh:
    - {a: 0.0, alpha: -1.5707963268, d: 0, theta: 0.0, lower: -2.96706, upper: 2.96706, velocity: 1.7, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: 1.5707963268, d: 0, theta: 0.0, lower: -2.094395, upper: 2.094395, velocity: 1.7, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: 1.5707963268, d: 0.3, theta: 0.0, lower: -2.96706, upper: 2.96706, velocity: 1.9, acceleration: 8.0,
      radius: 0.05}
    - {a: 0.0, alpha: -1.5707963268, d: 0, theta: 0.0, lower: -2.617994, upper: 2.617994, velocity: 2.2, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: -1.5707963268, d: 0.28, theta: 0.0, lower: -2.96706, upper: 2.96706, velocity: 2.4, acceleration: 8.0,
      radius: 0.045}
    - {a: 0.0, alpha: 1.5707963268, d: 0, theta: 0.0, lower: -2.094395, upper: 2.094395, velocity: 3.1, acceleration: 8.0,
      radius: 0}
    - {a: 0.0, alpha: 0, d: 0, theta: 0.0, lower: -3.054326, upper: 3.054326, velocity: 3.1, acceleration: 8.0,
      radius: 0}
    tcp:
      xyz: [0.0, 0.0, 0.14]
      rpy: [0.0, 0.0, 0.0]
    hand:
    - shape: capsule
      radius: 0.035
      length: 0.03
      pose:
        xyz: [0, 0, 0.035]
allow_contact:
- [left/link3, left/link5]
- [right/link3, right/link5]
- [left/link5, left/hand]
- [right/link5, right/hand]
