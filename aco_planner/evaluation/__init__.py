"""
The commands that measure the planner and the node.

Reproduction of the paper's Table 2, the benchmark against peers, perf, reliability, the
bad-input cases, the node's overhead, the demo and the plots.  Imports the core and the ROS
layer; nothing imports it back.
"""
