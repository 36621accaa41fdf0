# The demo's one touch: 10 N pushing the left forearm outward (+y) while the arm holds a posture.
description: 10 N outward push on the left forearm, 3.0 s to 4.5 s
touches:
  - link: LForeArm
    point: [0.06, 0.0, 0.0]    # m, LForeArm frame, on the forearm's axis
    force: [0.0, 10.0, 0.0]    # N, world frame
    onset: 3.0                 # s after the robot process starts
    duration: 1.5              # s, ramps included
    ramp: 0.02                 # s
