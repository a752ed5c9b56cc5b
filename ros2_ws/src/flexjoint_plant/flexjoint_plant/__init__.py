"""ROS 2 node of the simulated flexible-joint robot."""
