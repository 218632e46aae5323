"""Grid searches and what cleans their paths: A* (paper Sec. II-A) and jump point search over its
moves, A* over (cell, heading) that charges turns, Theta* and its fine polish on coarsened maps,
redundant-node removal (Sec. III-A), and OMPL's sampling-based baselines (RRT, RRT-Connect,
PRM). It may import `worlds`, `planner.geometry` and planner's core types (`problem`, `errors`,
`motion`); not the swarm, the reference or the registry.
"""
