# PAL Robotics TALOS from example-robot-data (install the `robots` extra): 32 joints, fixed base
# (pelvis welded to the world), legs, torso, arms, grippers and head all controlled.
name: talos
urdf: "example-robot-data:talos_data/robots/talos_reduced.urdf"
joints: all
default_posture:  # rad: the SRDF's half_sitting
  arm_left_1_joint: 0.25847
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -0.525366
  arm_left_7_joint: 0.1
  arm_right_1_joint: -0.25847
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -0.525366
  arm_right_7_joint: 0.1
  leg_left_3_joint: -0.411354
  leg_left_4_joint: 0.859395
  leg_left_5_joint: -0.448041
  leg_left_6_joint: -0.001708
  leg_right_3_joint: -0.411354
  leg_right_4_joint: 0.859395
  leg_right_5_joint: -0.448041
  leg_right_6_joint: -0.001708
  torso_2_joint: 0.006761
default_acceleration_limit: 20.0  # rad/s²; the URDF gives none
frames: [gripper_left_base_link, gripper_right_base_link, left_sole_link, right_sole_link, torso_2_link, head_2_link]
self_collision:
  mode: pairs
  pairs:  # hands against the torso and each other, as in PAL's own self-collision set
    - {body1: arm_left_7_link, body2: torso_2_link}
    - {body1: arm_right_7_link, body2: torso_2_link}
    - {body1: arm_left_5_link, body2: torso_2_link}
    - {body1: arm_right_5_link, body2: torso_2_link}
    - {body1: arm_left_7_link, body2: arm_right_7_link}
    - {body1: arm_left_5_link, body2: arm_right_5_link}
    - {body1: arm_left_7_link, body2: leg_left_3_link}
    - {body1: arm_right_7_link, body2: leg_right_3_link}
