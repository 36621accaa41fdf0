# How the approach speed bounds stop on contact (etc/experiments/stop_on_contact.yaml, the paper's first
# experiment): the same person's back and stops, with LShoulderRoll ramped from 0.6 rad (short of the
# back) towards 1.4 rad at a set speed (posture_sequence with interpolate) rather than sent to 1.4 at
# once (about 1 rad/s at the task's gain). A fast approach is detected within 100 ms, but its peak is
# the impact, before any reading can show the contact; a slow one gives the residual time to build
# before the force does, and is detected later. Conditions: no observer, the xgboost+history stop
# (δ = 2.0°) with the CUSUM test, and the same stop on the threshold alone.
description: 'stop on contact at a slow approach: the roll ramped at 0.15 and 0.05 rad/s'
duration: 10.0
scenario: ../scenarios/person_back.yaml
controller:
  robot: pepper
  timestep: 0.012
  integration: open_loop
  interface: {type: zenoh}
  tasks:
  - {type: posture, stiffness: 4.0}
  constraints:
  - {type: joint_limits}
  - {type: self_collision}
figure_joint: LShoulderRoll
cases:
- name: pitch 0.5, 0.15 rad per s
  plugins:
  - type: posture_sequence
    interpolate: true
    waypoints:
    - at: 0.0
      target: {LShoulderPitch: 0.5, LShoulderRoll: 0.6, LElbowYaw: -1.5, LElbowRoll: -0.1}
    - at: 1.5
      target: {LShoulderRoll: 0.6}
    - at: 6.833
      target: {LShoulderRoll: 1.4}
- name: pitch 0.8, 0.15 rad per s
  plugins:
  - type: posture_sequence
    interpolate: true
    waypoints:
    - at: 0.0
      target: {LShoulderPitch: 0.8, LShoulderRoll: 0.6, LElbowYaw: -1.5, LElbowRoll: -0.1}
    - at: 1.5
      target: {LShoulderRoll: 0.6}
    - at: 6.833
      target: {LShoulderRoll: 1.4}
- name: pitch 1.1, 0.15 rad per s
  plugins:
  - type: posture_sequence
    interpolate: true
    waypoints:
    - at: 0.0
      target: {LShoulderPitch: 1.1, LShoulderRoll: 0.6, LElbowYaw: -1.5, LElbowRoll: -0.1}
    - at: 1.5
      target: {LShoulderRoll: 0.6}
    - at: 6.833
      target: {LShoulderRoll: 1.4}
- name: pitch 0.5, 0.05 rad per s
  plugins:
  - type: posture_sequence
    interpolate: true
    waypoints:
    - at: 0.0
      target: {LShoulderPitch: 0.5, LShoulderRoll: 0.6, LElbowYaw: -1.5, LElbowRoll: -0.1}
    - at: 1.5
      target: {LShoulderRoll: 0.6}
    - at: 17.5
      target: {LShoulderRoll: 1.4}
- name: pitch 0.8, 0.05 rad per s
  plugins:
  - type: posture_sequence
    interpolate: true
    waypoints:
    - at: 0.0
      target: {LShoulderPitch: 0.8, LShoulderRoll: 0.6, LElbowYaw: -1.5, LElbowRoll: -0.1}
    - at: 1.5
      target: {LShoulderRoll: 0.6}
    - at: 17.5
      target: {LShoulderRoll: 1.4}
- name: pitch 1.1, 0.05 rad per s
  plugins:
  - type: posture_sequence
    interpolate: true
    waypoints:
    - at: 0.0
      target: {LShoulderPitch: 1.1, LShoulderRoll: 0.6, LElbowYaw: -1.5, LElbowRoll: -0.1}
    - at: 1.5
      target: {LShoulderRoll: 0.6}
    - at: 17.5
      target: {LShoulderRoll: 1.4}
conditions:
- {name: observer off}
- name: xgboost+history + CUSUM
  plugins:
  - type: contact_observer
    kind: xgboost+history
    models: pepper
    delta_deg: 2.0
    sequential: {}
    median_window: 3
  - &id001
    type: compliance
    dwell: null
    stiffness: 100.0
    gains:
      LShoulderPitch: {K_c: 0, K_v: 0}
      LShoulderRoll: {K_c: 0, K_v: 0}
      LElbowYaw: {K_c: 0, K_v: 0}
      LElbowRoll: {K_c: 0, K_v: 0}
- name: xgboost+history, threshold alone
  plugins:
  - {type: contact_observer, kind: xgboost+history, models: pepper, delta_deg: 2.0}
  - *id001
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
