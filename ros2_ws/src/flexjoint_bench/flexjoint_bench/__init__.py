"""flexjoint benchmarks (`make bench`, bench.py): core, scaling, ROS loop, real time, recorder."""
