# One human touch: a 10 N push across the left forearm, from the inside outwards (+y, away from the body),
# at the middle of the forearm. At the default posture (arms hanging, elbows bent) the forearm points
# forward-down, so +y is perpendicular to it. 10 N is the push level of the calibration
# (observer-feasibility.md); the 20 ms ramp is its step-like push. Times in s after reset.
description: 10 N outward push across the left forearm, 1.0 s to 2.5 s
touches:
  - link: LForeArm
    point: [0.06, 0.0, 0.0]    # m, LForeArm frame: on the forearm's axis, 6 cm from the elbow
    force: [0.0, 10.0, 0.0]    # N, world frame
    onset: 1.0                 # s
    duration: 1.5              # s, ramps included
    ramp: 0.02                 # s, in and out
