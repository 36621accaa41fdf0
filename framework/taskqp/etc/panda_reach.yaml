# Panda reaching a point with its hand, kinematic (perfect) robot.
robot: panda
timestep: 0.005  # s
interface: {type: kinematic}
solver: {backend: proxsuite}
tasks:
  - type: position
    name: hand
    frame: panda_hand
    position: [0.4, 0.2, 0.5]  # m, world
    stiffness: 20
    weight: 100
  - type: posture
    stiffness: 1
    weight: 0.01
constraints:
  - type: joint_limits
  - type: self_collision
