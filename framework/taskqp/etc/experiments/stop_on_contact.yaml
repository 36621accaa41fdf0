# The paper's first experiment (Sec. V, Fig. 5): a person sits beside Pepper, their back to the robot's
# left (etc/scenarios/person_back.yaml); Pepper opens its left arm (LShoulderRoll 0.1 → 1.4 rad) towards
# the back and must stop when it touches it. One case per LShoulderPitch target (the hand meets the back
# lower or higher); conditions: no observer (the arm keeps pushing) and each observer with the
# compliance law at K_c = K_v = 0 (stop on contact), held until the end (dwell: null): the paper's
# learned observer (XGBoost, shipped: `models: pepper`), the beyond-paper xgboost+history at
# guided_compliance's δ = 2.0°, and the raw threshold (ε_exp = 0) as the baseline; and the learned
# observer with Table I's gains (the arm yields). The stops hold the joints with a stiffness of 100 1/s²
# (damping 20 1/s) rather than the task's 4: q_d coasts ~2° past the detection, not ~10°.
description: stop on contact with a person's back, at several shoulder pitch targets
duration: 5.0  # s
scenario: ../scenarios/person_back.yaml
controller:
  robot: pepper
  timestep: 0.012
  integration: open_loop
  interface: {type: zenoh}
  tasks:
    - {type: posture, stiffness: 4.0}  # 1/s²: opens at up to ~1 rad/s
  constraints:
    - type: joint_limits
    - type: self_collision
figure_joint: LShoulderRoll
cases:
  - name: pitch 0.5
    plugins:
      - type: posture_sequence
        waypoints:
          - {at: 0.0, target: {LShoulderPitch: 0.5, LShoulderRoll: 0.1, LElbowYaw: -1.5, LElbowRoll: -0.1}}
          - {at: 1.5, target: {LShoulderRoll: 1.4}}
  - name: pitch 0.8
    plugins:
      - type: posture_sequence
        waypoints:
          - {at: 0.0, target: {LShoulderPitch: 0.8, LShoulderRoll: 0.1, LElbowYaw: -1.5, LElbowRoll: -0.1}}
          - {at: 1.5, target: {LShoulderRoll: 1.4}}
  - name: pitch 1.1
    plugins:
      - type: posture_sequence
        waypoints:
          - {at: 0.0, target: {LShoulderPitch: 1.1, LShoulderRoll: 0.1, LElbowYaw: -1.5, LElbowRoll: -0.1}}
          - {at: 1.5, target: {LShoulderRoll: 1.4}}
conditions:
  - name: observer off
  - name: learned observer
    plugins:
      - {type: contact_observer, models: pepper}
      - type: compliance
        dwell: null
        stiffness: 100.0  # 1/s²: brake the held joints
        gains:
          LShoulderPitch: {K_c: 0, K_v: 0}
          LShoulderRoll: {K_c: 0, K_v: 0}
          LElbowYaw: {K_c: 0, K_v: 0}
          LElbowRoll: {K_c: 0, K_v: 0}
  - name: learned, xgboost+history + CUSUM
    plugins:
      - {type: contact_observer, kind: xgboost+history, models: pepper, delta_deg: 2.0, sequential: {}, median_window: 3}
      - type: compliance
        dwell: null
        stiffness: 100.0  # 1/s²: brake the held joints
        gains:
          LShoulderPitch: {K_c: 0, K_v: 0}
          LShoulderRoll: {K_c: 0, K_v: 0}
          LElbowYaw: {K_c: 0, K_v: 0}
          LElbowRoll: {K_c: 0, K_v: 0}
  - name: learned, yield (Table I)
    plugins:
      - {type: contact_observer, models: pepper}
      - {type: compliance, dwell: null}  # the paper's Table I gains: the arm backs off the back
  - name: raw threshold
    plugins:
      - {type: contact_observer, kind: raw}
      - type: compliance
        dwell: null
        stiffness: 100.0  # 1/s²: brake the held joints
        gains:
          LShoulderPitch: {K_c: 0, K_v: 0}
          LShoulderRoll: {K_c: 0, K_v: 0}
          LElbowYaw: {K_c: 0, K_v: 0}
          LElbowRoll: {K_c: 0, K_v: 0}
table:
  - first_contact_s
  - detection_delay_ms
  - peak_delay_ms
  - saturation_delay_ms
  - travel_after_detection_deg
  - detections_before_contact
  - peak_contact_N
  - final_contact_N
  - contact_impulse_Ns
