# The paper's first experiment (Sec. V): a person sits beside Pepper, their back to the robot's left;
# Pepper opens its left arm (LShoulderRoll) towards the back. The back is a vertical capsule the hand
# meets at LShoulderRoll ≈ 0.85 rad with LShoulderPitch 0.8, LElbowYaw −1.5, LElbowRoll −0.1.
description: a person's back within reach of the left arm, no touches
obstacles:
  - name: person_back
    shape: capsule
    pos: [0.05, 0.55, 0.8]    # m, world (base_footprint): left of the robot, at chest height
    size: [0.12, 0.25]        # m: radius, half-length along the vertical
    rgba: [0.8, 0.6, 0.5, 1.0]
