# The contact/no-contact transition the paper left to future work: the arm holds a posture, hands
# press on it now and then, and the compliance law yields; when the contact ends, the joint either
# switches straight back to the generator's reference (the paper's behaviour) or keeps its last target
# for a dwell, then blends back. Measured: peak q̈_d, step-to-step jump of q̈_d and peak q̇_d at release.
description: release after contact — dwell and blend against an abrupt switch back, on a held posture
duration: 30.0  # s per run
controller:
  robot: pepper
  timestep: 0.012
  integration: open_loop
  interface: {type: zenoh}
  tasks:
    - {type: posture, stiffness: 10.0}  # 1/s²
  constraints:
    - type: joint_limits
    - type: self_collision
pushes:
  sites:
    - {link: l_wrist, point: [0.0, 0.0, 0.0]}
    - {link: LForeArm, point: [0.06, 0.0, 0.0]}
  start: 2.0
  gap: [2.5, 3.5]  # s: time to settle back between pushes
  duration: [0.5, 1.0]
  force: [8.0, 15.0]
  ramp: 0.05
  stiffness: 400.0
figure_joint: LShoulderPitch
cases:
  - name: held posture
    plugins:
      - type: posture_sequence
        waypoints:
          - {at: 0.0, target: {LShoulderPitch: 0.6, LShoulderRoll: 0.4, LElbowYaw: -1.2, LElbowRoll: -0.8}}
conditions:
  - name: dwell and blend
    plugins:
      - {type: contact_observer, models: pepper}
      - {type: compliance, dwell: 0.3, blend: 0.5}
  - name: abrupt release
    plugins:
      - {type: contact_observer, models: pepper}
      - {type: compliance, dwell: 0.0, blend: 0.0}
table:
  - pushes
  - detected_share
  - false_per_min
  - releases
  - release_qddot_peak
  - release_jump
  - release_qdot_peak
  - displacement_mm
