"""ROS-free numerical core of flexjoint (flexible-joint constrained robot dynamics and control)."""
