"""Every report, figure and CSV writer: the Table 6/7 report of a results file (`experiment`,
its data `model`, `stats`, `markdown`, `figures`), the execution and objective reports
(`execution`, `objective`), the APSO ablation (`ablation`), the PSO study's report (`study`),
map figures (`mapfigure`), the fine-map table of issue 17 (`finemaps`), the fleet batch's
report (`fleet`) and the one CSV writer (`csvfile`). It may import `worlds`, `planner`,
`sim.provenance` and `sim.batch` (to read results files), and matplotlib lazily; the CLI and
the scripts import it, nothing in
`sim.batch` or the simulation does.
"""
