"""flexjoint bags: rosbag2-compatible MCAP recording without rosbag2 (recorder.py, bag_writer.py), reading
(bag_reader.py), message definitions (msg_definitions.py) and ROS domain leases (ros_domain.py)."""
