"""
The collision world and what decides it.

``checker`` (:class:`CollisionWorld`: one interface over every obstacle type, every FCL call),
``voxelgrid`` (the occupancy bitmap and its exact segment test), ``cell_masks`` (a grid move's
cells against the bitmap), ``terrain`` (a terrain's raised mesh and its exact test) and
``prescreens`` (the exact pre-screens of the batch queries).
"""
