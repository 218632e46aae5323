"""Where the wall time of one `apso run` goes, stage by stage, in a fresh process.

    python scripts/run_phases.py run --world FILE --start i,j --goal i,j --rrd FILE --json

Runs the real command (`sim.cli.main`) with timers wrapped around its stages and prints one
JSON object: wall and CPU seconds per stage and the peak resident memory after each.
`scripts/bench_sim.py --cli-runs` starts it beside the plain `apso run` processes it times.
This file imports nothing heavy at the top, so its `imports` stage is what the command pays.
"""

from __future__ import annotations

import json
import sys
import time


def _peak_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KB on Linux


def _current_mb() -> float:
    """Resident memory now [MB] (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 2**20
    except OSError:
        return 0.0


def phases(cli_args: list[str]) -> dict:
    """Run `apso run` (sim.cli.main, the real command) in this process with timers wrapped around
    its stages, and return where the wall time went and the peak memory after each stage.

    Stages: imports (the modules the command imports, loaded up front), numba start (numba's
    compiled-code target, `sim.cli.startup.start_numba`; 0 in a tree without it), map load
    (`load_world`), problem set-up (start and goal checked: there the first kernels load), kernel
    load (the planner's `warm_up`: numba's cache), plan (`plan`, Eq. 32), world build and physics
    (the run's own `build_time_s` and the rest of `execute`), recording (the `_log_*` calls:
    building and sending rerun's components), write (the rest of `write_recording`: opening the
    file with its blueprint, flushing it), other (argument parsing, ruckig timing, the report,
    the JSON). Import time that a stage triggers lazily counts in the stage. Runs on an older
    tree too (PYTHONPATH), for before/after figures.

    Where the recording is written by a forked copy (`sim.pipeline.RecordingWriter`: rerun is
    imported there, during the run), `recording` is 0 and `write` is this process's wait for the
    copy after the run; `phases_cpu_s.recording_process` is the copy's CPU (rerun's import and
    the whole recording) and `recording_process_peak_rss_mb` its peak memory.
    """
    import functools
    import io
    from contextlib import redirect_stdout

    t_start, c_start = time.perf_counter(), time.process_time()
    wall: dict[str, float] = {}
    cpu: dict[str, float] = {}
    peak: dict[str, float] = {}
    now: dict[str, float] = {}

    active: set[str] = set()

    def timed(owner, attr: str, name: str, not_inside: tuple[str, ...] = ()):
        """Wrap owner.attr so its calls add to stage `name` (not those made inside `not_inside`)."""
        original = getattr(owner, attr)

        @functools.wraps(original)
        def wrapper(*a, **k):
            if any(n in active for n in not_inside):
                return original(*a, **k)
            active.add(name)
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return original(*a, **k)
            finally:
                active.discard(name)
                wall[name] = wall.get(name, 0.0) + time.perf_counter() - t0
                cpu[name] = cpu.get(name, 0.0) + time.process_time() - c0
                peak[name] = _peak_mb()
                now[name] = _current_mb()

        setattr(owner, attr, wrapper)

    import pybullet  # noqa: F401

    import planner.base
    import planner.swarm.apso
    import sim.cli
    import sim.cli.args
    import sim.execute
    import sim.pipeline
    import worlds.catalog

    forked = hasattr(sim.pipeline, "RecordingWriter")  # the recording in a forked copy
    if not forked:  # an older tree: the command imports rerun up front
        import rerun  # noqa: F401

        import sim.recording

    wall["imports"] = time.perf_counter() - t_start
    cpu["imports"] = time.process_time() - c_start
    peak["imports"] = _peak_mb()
    now["imports"] = _current_mb()
    timed(worlds.catalog, "load_world", "map_load")
    try:
        import sim.cli.startup

        timed(sim.cli.startup, "start_numba", "numba_start")
    except ImportError:  # a tree from before it
        pass
    timed(sim.cli.args, "problem_from_args", "problem")
    timed(planner.swarm.apso.APSO, "warm_up", "kernel_load")
    timed(planner.swarm.apso.APSO, "plan", "plan", not_inside=("kernel_load",))  # (warm-up plans)
    timed(sim.pipeline, "execute", "execute")
    child: dict[str, float] = {}
    if forked:  # this process waits for the copy: its wall time; the copy's CPU and peak memory
        writer = sim.pipeline.RecordingWriter
        own_write = writer.write

        def write(self, *a, **k):
            import resource

            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            try:
                return own_write(self, *a, **k)
            finally:
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                child["cpu_s"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
                child["peak_rss_mb"] = self.child_peak_rss_mb or 0.0

        writer.write = write
        timed(writer, "write", "write_recording")
    else:
        timed(sim.recording, "write_recording", "write_recording")
        logs = ("_log_properties", "_log_summary", "_log_static", "_log_top_down", "_log_series",
                "_log_nodes")
        for name in logs:
            timed(sim.recording, name, "recording")
    out = io.StringIO()
    with redirect_stdout(out):
        code = sim.cli.main(cli_args)
    total, total_cpu = time.perf_counter() - t_start, time.process_time() - c_start
    if code != 0:
        raise SystemExit(f"apso run failed (status {code})")
    ex = json.loads(out.getvalue())["execution"]
    phases = {k: wall.get(k, 0.0) for k in ("imports", "numba_start", "map_load")}
    phases["problem_setup"] = wall["problem"] - wall["map_load"]
    phases.update({k: wall.get(k, 0.0) for k in ("kernel_load", "plan")})
    phases["world_build"] = ex["build_time_s"]  # floor, shelves and walls, the robot, its settling
    phases["physics"] = wall["execute"] - ex["build_time_s"]  # the stepping loop and its samples
    phases["recording"] = wall.get("recording", 0.0)
    phases["write"] = wall["write_recording"] - phases["recording"]
    phases["other"] = total - sum(phases.values())
    phases_cpu = {k: cpu.get(k, 0.0) for k in ("imports", "numba_start", "map_load")}
    phases_cpu["problem_setup"] = cpu["problem"] - cpu["map_load"]
    phases_cpu.update({k: cpu.get(k, 0.0) for k in ("kernel_load", "plan")})
    phases_cpu["world_build_and_physics"] = cpu["execute"]
    phases_cpu["recording"] = cpu.get("recording", 0.0)
    phases_cpu["write"] = cpu["write_recording"] - phases_cpu["recording"]
    phases_cpu["other"] = total_cpu - sum(phases_cpu.values())
    if forked:  # the copy's own CPU (rerun's import and the whole recording) is not this process's
        phases_cpu["recording_process"] = child.get("cpu_s", 0.0)
    return {
        "recording_forked": forked,
        # the forked copy's peak resident memory (its pages shared with this process count in both)
        "recording_process_peak_rss_mb": child.get("peak_rss_mb"),
        "in_process_s": total,
        "in_process_cpu_s": total_cpu,
        "phases_s": phases,
        "phases_cpu_s": phases_cpu,
        "peak_rss_mb_after": peak,
        "rss_mb_after": now,
    }


if __name__ == "__main__":
    json.dump(phases(sys.argv[1:]), sys.stdout)
    sys.stdout.write("\n")
