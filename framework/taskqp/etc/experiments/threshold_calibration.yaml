# How the experiments' thresholds are chosen: the motion of guided_compliance.yaml on seeds it never uses
# (random_posture seed 1000 + run), with no push and no contact, through each observer at several δ;
# the table gives false detections per minute of that motion. guided_compliance uses the lowest δ with
# at most 0.5 a minute (half the issue's bound of 1, for the spread between seeds).
# xgboost+history flags at max(δ, κ·spread), its shipped spread models' threshold (docs/observer.md).
# `taskqp experiment threshold_calibration --seeds 5`.
description: threshold calibration — the guided motion without pushes, false detections against δ
duration: 40.0  # s per run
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
figure_joint: LShoulderRoll
cases:
  - name: random set-points
    plugins:
      - type: random_posture
        joints: [LShoulderPitch, LShoulderRoll, LElbowYaw, LElbowRoll]
        hold: [1.0, 3.0]
        margin: 0.1
        seed: 1000  # + the run's seed: motions guided_compliance never plays
conditions:
  - name: xgboost+history, 1.2°
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 1.2}
  - name: xgboost+history, 1.5°
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 1.5}
  - name: xgboost+history, 1.8°
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 1.8}
  - name: xgboost+history, 2.0°
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.0}
  - name: xgboost+history, 2.0° + CUSUM
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.0, sequential: {}, median_window: 3}
  - name: xgboost+history, 2.5°
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.5}
  - name: paper's xgboost, 2.5°
    plugins:
      - {type: contact_observer, models: pepper}
  - name: raw threshold, 2.0°
    plugins:
      - {type: contact_observer, kind: raw, delta_deg: 2.0}
table:
  - free_minutes
  - false_detections
  - false_per_min
