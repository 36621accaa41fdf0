# The paper's second experiment (Sec. V, Fig. 6): the four main left-arm joints go to random set-points
# while a person pushes the arm now and then; with the compliance law (Eq. 1, Table I's gains) the arm
# yields in the direction of the push. The pushes are hands pressing in (stiffness 400 N/m) with 5–20 N
# (what a hand would press with against a rigid arm), for 0.5–1 s, at random times, links and directions
# (uniform on the sphere). The observer: the shipped `xgboost+history` models (the paper's boosted trees
# with history features, `models: pepper`) at δ = 2.0°, the lowest threshold of etc/experiments/
# threshold_calibration.yaml (this motion on other seeds, no pushes) with at most 0.5 false alarms a
# minute, half the bound of the issue for the spread between seeds (0.3 measured; docs/experiments.md),
# with the CUSUM test beside it (`sequential`, pooled over the joints) and a median of 3 on r, their
# defaults chosen by scripts/tune_sequential.py on seeds 5–14, not these: a push too weak to lift |r|
# to δ but held is flagged. Conditions: compliance with the dwell-and-blend release, compliance switching straight back
# (the paper's abrupt release), the threshold alone (no CUSUM, no median), the paper's own observer
# (xgboost, 2.5°), the raw threshold (ε_exp = 0, the baseline) at the same δ, and the stiff arm (no
# compliance).
description: guided by touch — random set-points, scripted pushes, compliance against a stiff arm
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
pushes:
  sites:
    - {link: l_wrist, point: [0.0, 0.0, 0.0]}
    - {link: LForeArm, point: [0.06, 0.0, 0.0]}
    - {link: LBicep, point: [0.1, 0.0, 0.0]}
  start: 2.0
  gap: [1.5, 3.0]  # s of push-free motion between pushes
  duration: [0.5, 1.0]
  force: [5.0, 20.0]
  ramp: 0.05
  stiffness: 400.0
figure_joint: LShoulderRoll
cases:
  - name: random set-points
    plugins:
      - type: random_posture
        joints: [LShoulderPitch, LShoulderRoll, LElbowYaw, LElbowRoll]
        hold: [1.0, 3.0]
        margin: 0.1
        seed: 0  # + the run's seed
conditions:
  - name: compliance
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.0, sequential: {}, median_window: 3}
      - {type: compliance, dwell: 0.3, blend: 0.5}
  - name: compliance, abrupt release
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.0, sequential: {}, median_window: 3}
      - {type: compliance, dwell: 0.0, blend: 0.0}
  - name: compliance, threshold alone
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.0}
      - {type: compliance, dwell: 0.3, blend: 0.5}
  - name: compliance, paper's observer
    plugins:
      - {type: contact_observer, models: pepper}  # xgboost on the paper's features, δ = 2.5°
      - {type: compliance, dwell: 0.3, blend: 0.5}
  - name: compliance, raw threshold
    plugins:
      - {type: contact_observer, kind: raw, delta_deg: 2.0}
      - {type: compliance, dwell: 0.3, blend: 0.5}
  - name: stiff arm
    plugins:
      - {type: contact_observer, models: pepper, kind: xgboost+history, delta_deg: 2.0, sequential: {}, median_window: 3}
table:
  - pushes
  - detected_share
  - reachable_pushes
  - detected_of_reachable
  - detection_delay_ms
  - false_per_min
  - direction_correct
  - push_impulse_Ns
  - displacement_mm
  - release_qddot_peak
  - release_jump
  - release_qdot_peak
