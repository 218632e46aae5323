"""Planning: problem and path types, the exact geometry kernel, A*, pruning, PSO, APSO, baselines."""
