"""Real-time factor of the full model (simulated seconds per wall second).

Runs ``examples/scenarios/paper_cosine_vertical.toml`` (speed-up passenger car, CHN60
ballasted track, 160 km/h) and prints JSON:

    {"realtime_factor": ..., "realtime_factor_cpu": ..., "realtime_factor_with_setup": ...,
     "dof": ..., "dt": ...,
     "rail_modes": [vertical, lateral, torsion], "sleepers": ..., "first_run_compile_s": ...,
     "first_run_compile_cpu_s": ..., "cached_start_s": ..., "cached_start_cpu_s": ...,
     "first_run_jit_s": ..., "first_run_jit_cpu_s": ..., "first_run_parallel_compile": ...,
     "load_average_1min": ...}

``realtime_factor`` counts the time loop only (what grows with the run length);
``realtime_factor_cpu`` the same per CPU second of this process (user + system, every
thread), which other processes on a shared machine disturb much less than the wall
time; ``realtime_factor_with_setup`` adds assembly and the static equilibrium. The compile
times are measured in fresh subprocesses with an empty and then a warm Numba cache:
``*_s`` is the wall time inside the subprocess (imports, assembly, static equilibrium, the
compile or cache load, 0.01 s of simulation), ``*_cpu_s`` the user + system CPU time of the
whole subprocess (interpreter start included). ``first_run_jit_s`` is the compile alone:
the cold start less the cached start, which does everything else the cold one does.
``first_run_parallel_compile`` says whether the cold start compiled on two processes
(``solver.compilation``; ``VTCD_PARALLEL_COMPILE=0`` in the environment measures the
one-process compile, and the CPU time counts both processes). On a shared machine the wall time grows
with the load (printed as ``load_average_1min``, sampled before the cold start) and the
CPU time much less, so compare CPU times between runs.

Usage: python benchmarks/realtime.py [--json] [--seconds S] [--skip-compile]
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "scenarios" / "paper_cosine_vertical.toml"

_PROBE = """
import json, time, sys
t0 = time.perf_counter()
from solver.compilation import compile_kernel
from solver.run import simulate
from solver.scenario import load_scenario
info = compile_kernel()  # what simulate does first (here to report whether it used a child)
d = load_scenario(sys.argv[1]).model_dump()
d["run"]["distance"] = None
d["run"]["duration"] = 0.01
simulate(d)
print(json.dumps([time.perf_counter() - t0, info["parallel"]]))
"""


def _start_time(cache_dir):
    """(wall, cpu) seconds of one start-up probe in a fresh interpreter, and whether its
    compile used a second process (solver.compilation)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", _PROBE, str(SCENARIO)], capture_output=True, text=True, env=env,
                         check=True, timeout=600)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    wall, parallel = json.loads(out.stdout.strip().splitlines()[-1])
    return wall, cpu, parallel


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds to time")
    parser.add_argument("--skip-compile", action="store_true", help="do not measure cold and warm start-up")
    args = parser.parse_args()
    from solver.run import simulate
    from solver.scenario import load_scenario

    base = load_scenario(SCENARIO).model_dump()
    base["run"]["distance"] = None
    base["run"]["duration"] = 0.05
    simulate(base)  # compile / load the cache
    base["run"]["duration"] = args.seconds
    chunks = []
    t0 = time.perf_counter()
    results = simulate(base, progress=lambda frac, sim: chunks.append((time.perf_counter(), sim, time.process_time())))
    wall = time.perf_counter() - t0
    # Loop-only rate: from the first chunk boundary to the last.
    (t_first, s_first, c_first), (t_last, s_last, c_last) = chunks[0], chunks[-1]
    meta = results.metadata
    out = {
        "realtime_factor": (s_last - s_first) / (t_last - t_first),
        "realtime_factor_cpu": (s_last - s_first) / (c_last - c_first),
        "realtime_factor_with_setup": meta["simulated_s"] / wall,
        "dof": meta["dof"],
        "dt": meta["dt"],
        "rail_modes": meta["rail_modes"],
        "sleepers": meta["sleepers"],
        "window_length_m": meta["window_length_m"],
        "simulated_s": meta["simulated_s"],
        "scenario": SCENARIO.name,
        "goal_realtime_factor": 1.0,
    }
    if not args.skip_compile:
        out["load_average_1min"] = os.getloadavg()[0]
        with tempfile.TemporaryDirectory() as cache:
            out["first_run_compile_s"], out["first_run_compile_cpu_s"], parallel = _start_time(cache)
            out["cached_start_s"], out["cached_start_cpu_s"], _ = _start_time(cache)
        out["first_run_parallel_compile"] = parallel
        # The JIT compile alone: the cold start less what a start with a warm cache does
        # too (imports, assembly, the static equilibrium, loading the kernels, the run).
        out["first_run_jit_s"] = out["first_run_compile_s"] - out["cached_start_s"]
        out["first_run_jit_cpu_s"] = out["first_run_compile_cpu_s"] - out["cached_start_cpu_s"]
        out["goal_first_run_compile_s"] = 30.0
    print(json.dumps(out, indent=None if args.json else 1))


if __name__ == "__main__":
    main()
