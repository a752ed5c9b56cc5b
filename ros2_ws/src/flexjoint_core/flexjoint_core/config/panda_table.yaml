# Scenario "panda_table": Franka Emika Panda (7 arm joints, fingers locked, all joints flexible) pressing its
# tool on a table with a cycloidal rise to 20 N while the tool tip traces a 0.2 m line on the table at a fixed
# tool orientation. n = 7, m = 1: n - m = 6 motion coordinates = 2 on the plane + 3 of the tool orientation
# + 1 joint (panda_joint3, the redundancy).
# ROS 2 parameter file: every node reads /** and its own section (ros2 run ... --ros-args --params-file).
/**:
  ros__parameters:
    h_s: 0.001
    robot.urdf_path: "example-robot-data:panda_description/urdf/panda.urdf"
    robot.flexibility_path: "flexjoint_core:robots/panda_flexibility.yaml"
    robot.end_effector_frame: panda_hand_tcp
    robot.locked_joints: [panda_finger_joint1, panda_finger_joint2]
    robot.locked_positions: [0.0]
    initial_pose_deg: [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]   # tool axis (z) pointing down
    constraint.type: plane
    constraint.normal: [0.0, 0.0, -1.0]   # lambda > 0: the table pushes the tool up (the tool presses down)
    constraint.offset_m: .nan             # the table through the initial tool tip
    task.coordinates: [plane, orientation, joints]
    task.plane_basis: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]   # y_0 = x, y_1 = y of the tool tip [m]
    task.orientation.components: ["x", "y", "z"]           # tilt about x, y and turn about the tool axis
    task.orientation.reference_rpy_deg: [.nan]         # the initial tool orientation
    task.joints: [panda_joint3]
    duration_s: 1.6
flexjoint_plant:
  ros__parameters:
    substeps: 4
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
    warm_start: true                # (29) from theta'_k plus the last increment: at most 3 iterations
flexjoint_trajectory:
  ros__parameters:
    trajectory.kind: segments
    # motion channels: 0 x, 1 y [m]; 2, 3, 4 orientation [1]; 5 panda_joint3 [rad]; all start where they are
    trajectory.motion.start_values: [.nan]
    trajectory.motion.segment_channels: [1, 1]
    trajectory.motion.segment_kinds: [constant, cycloidal]
    trajectory.motion.segment_durations_s: [0.2, 1.0]
    trajectory.motion.segment_deltas: [0.0, 0.2]
    # force: cycloidal rise 0 -> 20 N over 0.1 s, then held
    trajectory.force.start_values: [0.0]
    trajectory.force.segment_channels: [0]
    trajectory.force.segment_kinds: [cycloidal]
    trajectory.force.segment_durations_s: [0.1]
    trajectory.force.segment_deltas: [20.0]
