"""
The grid searches of the geodesic layering.

``kernels`` (the compiled searches on the 26-connected grid, deciding collisions as they go)
and ``state`` (a search's state between calls, the arrays a world's plans share, the corridor).
"""
