# `taskqp demo`: Pepper's left arm moves through three postures on the simulated robot (MuJoCo,
# Pepper-like actuation) over Zenoh; the demo sets the endpoint to the robot process it starts.
robot: pepper
timestep: 0.012  # s, Pepper's DCM cycle
duration: 7.0  # s
integration: open_loop  # as in the paper: the QP integrates its own desired state
interface: {type: zenoh, timeout: 2.0}
tasks:
  - type: posture
    stiffness: 10.0  # 1/s²
constraints:
  - type: joint_limits
  - type: self_collision
plugins:
  - type: posture_sequence
    waypoints:
      - {at: 0.0, target: {LShoulderPitch: 0.2, LShoulderRoll: 0.3, LElbowYaw: -1.2, LElbowRoll: -0.6}}
      - {at: 2.0, target: {LShoulderPitch: -0.3, LShoulderRoll: 0.5, LElbowRoll: -0.9}}
      - {at: 5.0, target: {LShoulderPitch: 1.5, LShoulderRoll: 0.15, LElbowYaw: -1.2, LElbowRoll: -0.5}}
