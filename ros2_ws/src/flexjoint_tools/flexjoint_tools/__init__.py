"""flexjoint tools: rosbag2-compatible MCAP recording without rosbag2 (see recorder.py, bag_writer.py)."""
