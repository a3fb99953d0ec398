"""
The graphs the colony walks.

``planes`` (the paper's planes and their exact optimum), ``geodesic`` (the geodesic
layering's graph), ``geodesic_build`` (its build's steps), ``allowed_rows`` (its compiled
Allowed rows), ``graphs`` (a world's kept geodesic graphs) and ``plan_graph`` (one plan's
graph behind one interface).
"""
