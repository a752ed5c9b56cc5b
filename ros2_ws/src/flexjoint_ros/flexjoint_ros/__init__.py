"""ROS 2 glue every flexjoint node uses: topic names and QoS, message conversions, parameter declaration
from the core's tables, the node entry point, diagnostics.

Imports only flexjoint_core, flexjoint_msgs and ROS."""
