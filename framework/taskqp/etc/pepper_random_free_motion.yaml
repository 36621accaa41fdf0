# Free motion as in the paper's second experiment: the four main left-arm joints move to random
# set-points, nothing touches the arm. Drives a running `taskqp sim pepper --lockstep`; logs the
# ground truth too (interface.truth.*), so a run doubles as observer training data (ε = q_d − q
# with its desired-trajectory features q̇_d, q̈_d, τ_d, and the proof that no force acted).
robot: pepper
timestep: 0.012  # s
duration: 60.0  # s
integration: open_loop
interface: {type: zenoh, truth: true}
tasks:
  - type: posture
    stiffness: 20.0  # 1/s²: fast enough to reach 2–3 rad/s on the shoulder
constraints:
  - type: joint_limits
  - type: self_collision
    margin: 0.05  # m: the real arm lags q_d by centimetres; free-motion data must not touch the body
plugins:
  - type: random_posture
    joints: [LShoulderPitch, LShoulderRoll, LElbowYaw, LElbowRoll]
    hold: [0.5, 2.0]  # s between set-points
    margin: 0.05
    seed: 1
log:
  path: out/pepper_random_free_motion.parquet
