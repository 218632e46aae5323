"""The experiment runner: a (world or scenario row) x algorithm x seed batch (`experiment`), its
cases (`cases`) and tasks (`task`: plan, check, optionally execute one row), the JSON Lines
results file and its lock (`results_file`), the driver both batch kinds run on (`driver`: lock,
resume, executor, rows, progress), the local process pool (`local_pool`), what a failed
task reports (`task_failure`), the Ray executor (`sim.batch.ray`), and fleet batches: map x
scenario x N x seed x delays fleet runs (`fleet`, one run and its row in `fleet_task`) on the same
executors and results-file lock. It may import `worlds`,
`planner`, `controller` and the simulation modules of `sim` (`sim.execute`, `sim.pipeline`,
`sim.robot`, ...); not `sim.reports` or `sim.cli`.
"""
