"""ROS 2 shell of the flexjoint controller and trajectory; conversions shared by the flexjoint nodes."""
