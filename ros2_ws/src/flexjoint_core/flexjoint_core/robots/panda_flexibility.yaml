# Joint flexibility of the Franka Emika Panda arm (7 joints; the two finger joints are locked by the scenario:
# robot.locked_joints), for the URDF example-robot-data:panda_description/urdf/panda.urdf (PyPI
# example-robot-data 6.0.0). Schema: see paper_3r_flexibility.yaml.
#
# Sources and assumptions (neither Franka nor the URDF publish the transmission's stiffness):
# - Stiffness. Source: Harmonic Drive AG, CHA series manual, doc. 1018854 12/2015 V01, section 4.2
#   "Calculation of the torsion angle", p. 68 (e.g. manualshive.com/en/manual/harmonic-drive/cha/3953713?page=68):
#   a harmonic-drive gear with K1 = 6.7e4 N m/rad (0 .. T1 = 29 N m), K2 = 1.1e5 N m/rad (T1 .. T2 = 108 N m),
#   K3 = 1.2e5 N m/rad. ASSUMPTIONS (not checked here): that gear is a size 32 (the CSF/CSG catalogue's
#   torsional stiffness table holds K1..K3 per size; check it there), a size 32 is right for 150 N m (the UR5
#   base joint's rating), the Panda's gears are sized for their rated torques, the URDF effort limits (87 N m
#   joints 1-4, 12 N m joints 5-7), and the stiffness scales with the rated torque: K1 * 87/150 = 3.9e4 and
#   K1 * 12/150 = 5.4e3 N m/rad. The low-torque value K1 is used (the task's joint torques stay low).
#   Joints with torque sensors (the Panda has one per joint) are softer than their gear alone: take these as
#   a plausible upper order (published values for such arms: 10^3 - 10^4 N m/rad).
# - Gear ratio 100: ASSUMPTION (a standard Harmonic Drive ratio).
# - Rotor inertia: ASSUMPTION, of the order of frameless motors for these torques: 5e-5 kg m^2 (joints 1-4),
#   1e-5 kg m^2 (joints 5-7); reflected r^2 I^r = 0.5 and 0.1 kg m^2.
# - Damping 0 (transmission and rotor): ASSUMPTION, as in the paper's example.
end_effector_frame: panda_hand_tcp
initial_pose_deg: [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]   # tool axis (z) pointing down
gravity_m_s2: [0.0, 0.0, -9.81]
joints:
  panda_joint1: {stiffness_n_m_per_rad: 3.9e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 5.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  panda_joint2: {stiffness_n_m_per_rad: 3.9e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 5.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  panda_joint3: {stiffness_n_m_per_rad: 3.9e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 5.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  panda_joint4: {stiffness_n_m_per_rad: 3.9e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 5.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  panda_joint5: {stiffness_n_m_per_rad: 5.4e3, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 1.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  panda_joint6: {stiffness_n_m_per_rad: 5.4e3, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 1.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  panda_joint7: {stiffness_n_m_per_rad: 5.4e3, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 1.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
