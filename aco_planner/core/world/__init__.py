"""
Worlds: what a plan is asked on.

``spec`` (the world file format, its validation, :class:`WorldSpec`), ``files`` (loading any
world file by its suffix) and ``mapfiles`` (MovingAI and OctoMap voxel maps, clouds as cells).
"""
