# The simulated Pepper: actuation and scene of taskqp.sim.SimRobot (schema: taskqp/sim/config.py).
# "feasibility" = ../shared/reference/observer-feasibility.md (a calibrated 5-joint Pepper-like arm);
# "actuation" = ../shared/reference/pepper-actuation-and-baselines.md §2. Each comment gives the
# default (d:) of the schema and why the value is what it is. Pepper's PD gains, friction, rotor
# inertia and backlash are not published: the arm values are calibrated (docs/simulation.md).

control_dt: 0.012     # s, d: 0.012. Pepper's DCM cycle (actuation §2: mc_naoqi_dcm, mc_naoqi Timestep 0.012)
physics_dt: 0.001     # s, d: 0.001. 12 steps per cycle; the feasibility model ran at 1 ms (stable with armature)
latency_cycles: 1     # d: 1. A command sent at cycle c is used during c+1 (feasibility; DCM timed commands)
watchdog_cycles: 25   # d: 25. The robot process holds the last reference after 25 cycles (0.3 s) without a command
settle_time: 0.5      # s, d: 0.5. reset() lets gravity take up the backlash and the PD sag before time 0
floor: true           # d: true. Pepper stands on the floor (fixed base at base_footprint)

encoder:
  bits: 12            # d: 12. Counts per turn (0.088°); NAO's magnetic encoders are 12-bit, Pepper's unknown (actuation §2)
  noise_std: 0.0003   # rad, d: 3e-4. Feasibility model's encoder noise; added before quantization, as in an ADC

actuators:
  # Arm values: the feasibility calibration, which met sag < 5°, push deflection > 5° and > 2.5° free-motion
  # error on the shoulders. armature kg·m², kp N·m/rad, kd N·m·s/rad, coulomb N·m, viscous N·m·s/rad, backlash rad.
  default:
    kp: 20.0          # d: none. Elbow-class gain of the feasibility arm
    kd: 0.4           # d: none. Feasibility elbow value (about 0.3 of critical damping with the arm's inertia)
    armature: 0.006   # d: none. Feasibility elbow rotor inertia
    coulomb: 0.08     # d: none. Feasibility elbow dry friction
    viscous: 0.04     # d: none. Feasibility elbow viscous friction
    backlash: 0.01309 # d: none. 0.75°: feasibility value; at 2° the learned observer fails at 2.5°
    stiffness: 1.0    # d: none. NAOqi stiffness 1 = full URDF effort (mc_naoqi ramps to 1, actuation §2)
  joints:
    # Left arm (feasibility table, in its order); the right arm mirrors it.
    LShoulderPitch: {kp: 40.0, kd: 1.0, armature: 0.015, coulomb: 0.15, viscous: 0.10}
    LShoulderRoll: {kp: 30.0, kd: 0.8, armature: 0.012, coulomb: 0.10, viscous: 0.08}
    LElbowYaw: {}
    LElbowRoll: {coulomb: 0.06}
    LWristYaw: {kp: 2.0, kd: 0.03, armature: 0.001, coulomb: 0.01, viscous: 0.005}
    RShoulderPitch: {kp: 40.0, kd: 1.0, armature: 0.015, coulomb: 0.15, viscous: 0.10}
    RShoulderRoll: {kp: 30.0, kd: 0.8, armature: 0.012, coulomb: 0.10, viscous: 0.08}
    RElbowYaw: {}
    RElbowRoll: {coulomb: 0.06}
    RWristYaw: {kp: 2.0, kd: 0.03, armature: 0.001, coulomb: 0.01, viscous: 0.005}
    # Head: assumption. Yaw carries 0.006 kg·m² with no gravity load, pitch 0.025 kg·m² and up to ~1 N·m of
    # gravity at its limits: shoulder-like gains keep the sag near 1.5°.
    HeadYaw: {kp: 20.0, kd: 0.3}
    HeadPitch: {kp: 40.0, kd: 0.8, armature: 0.012}
    # Legs: assumption. The knee carries ~17 kg at ~0.4 m (an inverted pendulum of m·g·l ≈ 70 N·m/rad):
    # kp must exceed that by far, and NAOqi forbids softening the lower body (actuation §2). Less backlash
    # than the arms keeps the torso, and so the shoulders, from wobbling.
    HipRoll: {kp: 300.0, kd: 10.0, armature: 0.05, coulomb: 0.3, viscous: 0.5, backlash: 0.00436}
    HipPitch: {kp: 400.0, kd: 15.0, armature: 0.08, coulomb: 0.4, viscous: 0.8, backlash: 0.00436}
    KneePitch: {kp: 600.0, kd: 25.0, armature: 0.1, coulomb: 0.5, viscous: 1.0, backlash: 0.00436}

constraints:
  # MuJoCo constraint softness. solref = (time constant s, damping ratio); time constants >= 2·physics_dt.
  friction_solref: [0.002, 1.0]                 # d: (0.002, 1). Default 0.02 lets a joint creep under 80% of the friction
  friction_solimp: [0.99, 0.999, 0.001, 0.5, 2] # d: same. Near-hard friction cone (MuJoCo default dmax 0.95)
  backlash_solref: [0.002, 1.0]                 # d: (0.002, 1). A stiff gear flank: the gap is a dead zone, not a spring
  stop_solref: [0.004, 1.0]                     # d: (0.004, 1). The mechanical stop, firm but not a bounce
  stop_margin: 0.02                             # rad, d: 0.02. Stop 1.1° past the URDF limit (commands are clamped to it)

# Static things the robot can touch; none by default (scenario files and experiments add a person's back).
obstacles: []                                   # d: []
