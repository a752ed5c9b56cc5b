# Scenario "mujoco_model_error": the paper's "model_error" (model 20 % heavier and stiffer; Figs 4-6) on MuJoCo:
# unilateral, compliant, frictionless contact with the plane, with the settings docs/mujoco.md found to hold the
# stiff force loop (semi-implicit Euler at 0.25 ms, contact time constant 0.5 ms, low constant impedance).
# Section 4 of the paper: 3R arm, all joints flexible, 50 N on the plane x1 = x1_0 while moving 0.5 m along it.
# ROS 2 parameter file: every node reads /** and its own section (ros2 run ... --ros-args --params-file).
/**:
  ros__parameters:
    h_s: 0.001                      # sample period [s]
    robot.urdf_path: ""             # "": the packaged paper_3r.urdf
    robot.flexibility_path: ""      # "": the packaged paper_3r_flexibility.yaml
    initial_pose_deg: [-30.0, 120.0, -150.0]
    constraint.type: plane
    constraint.normal: [1.0, 0.0, 0.0]
    constraint.offset_m: .nan       # through the initial end point: x1_0 = 0.3170 m
    duration_s: 1.0
flexjoint_plant:
  ros__parameters:
    engine: mujoco                  # MuJoCo plant (flexjoint_core.mujoco_plant); substeps unused
    mujoco.timestep_s: 0.00025      # 4 MuJoCo steps per sample
    mujoco.integrator: Euler        # semi-implicit Euler: damps the contact's own dynamics
    mujoco.solref: [0.0005, 1.0]    # contact time constant [s], damping ratio (softer: the loop diverges)
    mujoco.solimp: [0.1, 0.1, 0.001, 0.5, 2.0]  # low, constant impedance
    mujoco.condim: 1                # frictionless point contact
    mujoco.friction: [0.0, 0.0, 0.0]
    mujoco.cone: pyramidal
    mujoco.solreffriction: [0.0, 0.0]
    mujoco.contact_radius_m: 0.001  # contact sphere at the end point
    mode: lockstep
    timeout_s: 2.0
flexjoint_controller:
  ros__parameters:
    gains.alpha_rad_s: [50.0]
    gains.beta_rad_s: [600.0]
    gains.integral: false
    force_source: measured
    tolerance: 1.0e-10
    max_iterations: 20
    model_error.mass_scale: 1.2            # link (and motor) masses and inertias in the controller's model
    model_error.stiffness_scale: 1.2       # spring constants in the controller's model
    model_error.rotor_inertia_scale: 1.2   # rotor inertias in the controller's model
flexjoint_trajectory:
  ros__parameters:
    trajectory.kind: paper
    trajectory.t1_s: 0.05
    trajectory.t_s: 0.5
    trajectory.t2_s: 0.05
    trajectory.y_start_m: [0.66, 0.22]
    trajectory.travel_m: [0.5, -0.5]
    trajectory.force_n: 50.0
