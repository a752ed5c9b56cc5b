"""Test-session isolation: every pytest run talks DDS on its own domain, on localhost only.

Set before any test imports rclpy, so that two test runs (or a test run and a demo) on one machine do not
see each other's topics.
"""

import os

if "FLEXJOINT_TEST_DOMAIN_ID" in os.environ:
    os.environ["ROS_DOMAIN_ID"] = os.environ["FLEXJOINT_TEST_DOMAIN_ID"]
else:
    # 101..199, different for concurrent runs with high probability; 0 (the default domain) is never used
    os.environ["ROS_DOMAIN_ID"] = str(101 + os.getpid() % 99)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
