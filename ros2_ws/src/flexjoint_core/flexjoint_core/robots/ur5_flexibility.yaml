# Joint flexibility of the Universal Robots UR5 (6 joints), for the URDF
# example-robot-data:ur_description/urdf/ur5_robot.urdf (PyPI example-robot-data 6.0.0).
# Schema: see paper_3r_flexibility.yaml.
#
# Sources and assumptions (Universal Robots does not publish the transmission's stiffness):
# - Stiffness. Source: Harmonic Drive AG, CHA series manual, doc. 1018854 12/2015 V01, section 4.2
#   "Calculation of the torsion angle", p. 68 (e.g. manualshive.com/en/manual/harmonic-drive/cha/3953713?page=68):
#   a harmonic-drive gear with K1 = 6.7e4 N m/rad (0 .. T1 = 29 N m), K2 = 1.1e5 N m/rad (T1 .. T2 = 108 N m),
#   K3 = 1.2e5 N m/rad. ASSUMPTIONS (not checked here): that gear (a size 32 in the CSF/CSG catalogue's
#   torsional stiffness table; check it there) is the gear of joints 1-3 (rated 150 N m, the URDF effort
#   limits): K1 = 6.7e4 N m/rad; the wrist joints (28 N m) have a gear whose stiffness scales with the rated
#   torque: K1 * 28/150 = 1.25e4 N m/rad. The low-torque value K1 is used. Whole joints (bearings, housings)
#   are softer than their gear alone: take these as a plausible upper order.
# - Gear ratio 100: ASSUMPTION (a standard Harmonic Drive ratio).
# - Rotor inertia: ASSUMPTION, of the order of frameless motors for these torques: 1e-4 kg m^2 (joints 1-3),
#   2e-5 kg m^2 (wrists); reflected r^2 I^r = 1.0 and 0.2 kg m^2.
# - Damping 0 (transmission and rotor): ASSUMPTION, as in the paper's example.
end_effector_frame: tool0
initial_pose_deg: [0.0, -60.0, 100.0, -130.0, -90.0, 0.0]   # tool axis (z) pointing down
gravity_m_s2: [0.0, 0.0, -9.81]
joints:
  shoulder_pan_joint:  {stiffness_n_m_per_rad: 6.7e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 1.0e-4, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  shoulder_lift_joint: {stiffness_n_m_per_rad: 6.7e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 1.0e-4, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  elbow_joint:         {stiffness_n_m_per_rad: 6.7e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 1.0e-4, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  wrist_1_joint:       {stiffness_n_m_per_rad: 1.25e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 2.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  wrist_2_joint:       {stiffness_n_m_per_rad: 1.25e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 2.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
  wrist_3_joint:       {stiffness_n_m_per_rad: 1.25e4, damping_n_m_s_per_rad: 0.0, rotor_inertia_kg_m2: 2.0e-5, rotor_damping_n_m_s_per_rad: 0.0, gear_ratio: 100.0}
