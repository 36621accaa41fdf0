# Pepper spreads its hands: the left wrist 0.5 m to the left of the right wrist (world axes),
# on the in-process kinematic robot. Needs `pip install -e docs/examples/taskqp-example-task`.
# Run: taskqp run docs/examples/taskqp-example-task/etc/hands_apart.yaml
robot: pepper
timestep: 0.012  # s
duration: 2.0  # s
interface: {type: kinematic}
tasks:
  - type: relative_position  # from the taskqp-example-task package
    name: hands
    frame: l_wrist
    relative_to: r_wrist
    offset: [0.0, 0.5, 0.0]  # m; at the default posture it is (0, 0.367, 0)
    stiffness: 25  # 1/s²; damping defaults to 2√25 = 10 1/s
    weight: 100
  - type: posture  # keeps the rest of the body near where it started
    stiffness: 1
    weight: 0.01
constraints:
  - type: joint_limits
  - type: self_collision
