"""
The gridded workspace (paper section 2).

``workspace`` (the grid P(i, j, k), the planes and their Allowed sets), ``region`` (boxes of
the grid a plan builds its graph in) and ``snapping`` (start and goal onto the grid).
"""
