# Joint flexibility and set-up of the 3R spatial arm of section 4 (link side: paper_3r.urdf).
#
# Schema (read by flexjoint_core.robot_model.load_robot):
#   end_effector_frame    name of a URDF frame; its origin is the end point x = phi(theta)
#   initial_pose_deg      theta_0 [deg], one value per URDF joint, in URDF (Pinocchio) joint order
#   gravity_m_s2          gravity acceleration vector in the world frame [m/s^2]
#   joints                one entry per actuated URDF joint, by joint name; every key is required:
#     stiffness_n_m_per_rad          k_i   > 0, transmission spring, link side
#     damping_n_m_s_per_rad          d_i  >= 0, structural damping of the transmission, link side
#     rotor_inertia_kg_m2            I_i^r > 0, rotor inertia about its axis, motor side (not reflected)
#     rotor_damping_n_m_s_per_rad    D_i^r >= 0, rotor viscous damping, motor side (not reflected)
#     gear_ratio                     r_i   > 0 [-]; the model uses I = r^2 I^r and D^r = r^2 D_i^r
end_effector_frame: end_effector
initial_pose_deg: [-30.0, 120.0, -150.0]
gravity_m_s2: [0.0, -9.81, 0.0]
joints:
  joint1:
    stiffness_n_m_per_rad: 5000.0
    damping_n_m_s_per_rad: 0.0
    rotor_inertia_kg_m2: 4.0e-5
    rotor_damping_n_m_s_per_rad: 0.0
    gear_ratio: 100.0
  joint2:
    stiffness_n_m_per_rad: 5000.0
    damping_n_m_s_per_rad: 0.0
    rotor_inertia_kg_m2: 5.0e-5
    rotor_damping_n_m_s_per_rad: 0.0
    gear_ratio: 100.0
  joint3:
    stiffness_n_m_per_rad: 5000.0
    damping_n_m_s_per_rad: 0.0
    rotor_inertia_kg_m2: 2.3e-5
    rotor_damping_n_m_s_per_rad: 0.0
    gear_ratio: 100.0
