# Scenario "model_error_integral_consistent": as model_error_integral, with the paper's literal force source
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
    substeps: 4                     # RK4 substeps per sample (0.25 ms)
    mode: lockstep
    timeout_s: 2.0
flexjoint_controller:
  ros__parameters:
    gains.alpha_rad_s: [50.0]
    gains.beta_rad_s: [600.0]
    gains.integral: true
    force_source: consistent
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
