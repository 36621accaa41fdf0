# Free motion as in the paper's second experiment: the four main left-arm joints move to random
# set-points at random speeds, nothing touches the arm. `taskqp observer collect` runs it against
# robot processes it starts (docs/observer.md); `taskqp run` drives a running
# `taskqp sim pepper --lockstep` and logs the ground truth too (interface.truth.*).
robot: pepper
timestep: 0.012  # s
duration: 60.0  # s
integration: open_loop
interface: {type: zenoh, truth: true}
tasks:
  - type: posture
    stiffness: 100.0  # 1/s²: with the plugin's reference velocity and acceleration, q_d follows it closely
constraints:
  - type: joint_limits
  # No extra margin: one margin for every pair would pin LShoulderRoll (LBicep sits 3.0–4.8 cm from the
  # torso over its whole range). The module's per-pair distances stay as a last resort; the plugin's
  # clearance keeps the paths away from the body, and the collector drops what still touches (truth).
  - type: self_collision
plugins:
  - type: random_posture
    joints: [LShoulderPitch, LShoulderRoll, LElbowYaw, LElbowRoll]
    hold: [0.1, 1.0]  # s of pause at each set-point
    margin: 0.02  # × joint range kept away from each limit
    speed: [0.5, 3.0]  # rad/s, peak joint speed of a motion
    profiles: [quintic, damped]
    retarget: 0.3  # share of motions cut by a new set-point mid-way
    clearance: 0.025  # m between moved links and their self-collision partners along each path
    seed: 1
log:
  path: out/pepper_random_free_motion.parquet
