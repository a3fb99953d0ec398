"""
The paper's method.

``fuzzy`` (the fuzzy Q controller, Table 1), ``colony`` (the improved and the conventional
ACO, Eq. 1 and Eq. 2, on any layering's graph) and ``colony_loops`` (its compiled loops).
"""
