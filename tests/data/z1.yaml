# Unitree Z1 from example-robot-data, written for the tests: a mesh robot (its gripper's collision
# geometry is two STL meshes, 21,745 and 11,528 vertices) that nothing else in taskqp describes.
name: z1
urdf: "example-robot-data:z1_description/urdf/z1.urdf"
joints: [joint1, joint2, joint3, joint4, joint5, joint6]  # the gripper joint is locked closed
default_posture: {joint2: 1.0, joint3: -1.0}  # rad
default_acceleration_limit: 20.0  # rad/s²
self_collision:
  mode: pairs  # the gripper and the forearm against the base and the upper arm
  pairs:
    - {body1: gripperStator, body2: link00}
    - {body1: gripperStator, body2: link02}
    - {body1: gripperMover, body2: link00}
    - {body1: gripperMover, body2: link02}
    - {body1: link04, body2: link00}
