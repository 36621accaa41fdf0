# Pepper's left arm moves through a few postures: drives a running `taskqp sim pepper` over Zenoh
# (loopback, tcp/127.0.0.1:7447). The same motion on the kinematic robot: etc/pepper_posture_kinematic.yaml.
robot: pepper
timestep: 0.012  # s, Pepper's DCM cycle
duration: 6.0  # s
integration: open_loop
interface: {type: zenoh}  # etc/zenoh/controller.json5 defaults: loopback, port 7447
solver: {backend: proxsuite}
tasks:
  - type: posture
    stiffness: 10.0  # 1/s²; damping defaults to 2√stiffness
    weight: 1.0
constraints:
  - type: joint_limits
  - type: self_collision
plugins:
  - type: posture_sequence
    waypoints:
      - {at: 0.0, target: {LShoulderPitch: 0.0, LShoulderRoll: 0.3, LElbowYaw: -1.2, LElbowRoll: -0.5}}
      - {at: 2.0, target: {LShoulderPitch: -0.6, LShoulderRoll: 0.6, LElbowRoll: -1.0}}
      - {at: 4.0, target: {LShoulderPitch: 1.5, LShoulderRoll: 0.15, LElbowYaw: -1.2, LElbowRoll: -0.5}}
log:
  path: out/pepper_posture.parquet
