"""
The ROS 2 layer: the node, the message <-> numpy conversions and the client helpers.

Imports the core, never the evaluation commands.
"""
