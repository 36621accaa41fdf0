# Franka Emika Panda from example-robot-data (install the `robots` extra). Fingers locked open.
name: panda
urdf: "example-robot-data:panda_description/urdf/panda.urdf"
joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
default_posture:  # rad: Franka's "ready" pose
  panda_joint4: -2.356
  panda_joint6: 1.571
  panda_joint7: 0.785
  panda_finger_joint1: 0.02
  panda_finger_joint2: 0.02
# Franka's datasheet accelerations (rad/s²), joints 1-7.
limits:
  panda_joint1: {acceleration: 15.0}
  panda_joint2: {acceleration: 7.5}
  panda_joint3: {acceleration: 10.0}
  panda_joint4: {acceleration: 12.5}
  panda_joint5: {acceleration: 15.0}
  panda_joint6: {acceleration: 20.0}
  panda_joint7: {acceleration: 20.0}
frames: [panda_hand, panda_link7, panda_link0]
self_collision:
  mode: auto
  srdf: "example-robot-data:panda_description/srdf/panda.srdf"
