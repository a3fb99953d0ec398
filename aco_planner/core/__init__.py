"""
The ROS-free planning core.

World files and their validation, the FCL collision world, the gridded workspace with its
planes and Allowed sets, the layered graph and its exact optimum, the fuzzy Q controller,
the improved and conventional ACO, the parameter schema and the plan result.  Imports no
rclpy and no message package.
"""
