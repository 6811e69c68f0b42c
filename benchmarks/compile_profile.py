"""Where the cold start goes: Numba's compile time per kernel function, from an empty cache.

Runs 0.01 s of ``examples/scenarios/paper_cosine_vertical.toml`` (or ``--scenario``) in a
fresh interpreter with a fresh, empty Numba cache, listening to Numba's compile events
(``numba.core.event``), and prints JSON:

    {"cpu_s": ..., "compile_cpu_s": ..., "llvm_cpu_s": ..., "load_average_1min": ...,
     "functions": [[name, compiles, exclusive_cpu_s, llvm_cpu_s], ...]}

``cpu_s`` is the user + system CPU time of the whole subprocess (as
``benchmarks/realtime.py``'s ``first_run_compile_cpu_s``); ``compile_cpu_s`` the part inside
Numba's compiles; per function ``exclusive_cpu_s`` is its own compile (type inference,
lowering, LLVM of its library, cache write), without the callees it compiled on the way,
and ``llvm_cpu_s`` the part of it under Numba's LLVM lock (optimising and generating the
machine code of its library, which holds a linked copy of every callee not inlined).
The probe compiles in one process (``VTCD_PARALLEL_COMPILE=0``), so that every function is
listed; ``benchmarks/realtime.py`` times the cold start as a run does it, on two processes.
The CPU times of one run move by about 10 % with the machine (docs/engine.md): compare two
kernels by alternating or simultaneous runs.

Usage: python benchmarks/compile_profile.py [--scenario PATH] [--top N]
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "scenarios" / "paper_cosine_vertical.toml"

_PROBE = r"""
import json, sys, time
from numba.core import event

stack = []  # [name, cpu at start, cpu of nested compiles, llvm cpu]
rows = {}
llvm_start = [0.0]


class Listener(event.Listener):
    def on_start(self, ev):
        if ev.kind == "numba:compile":
            f = ev.data["dispatcher"].py_func
            stack.append([f.__module__ + "." + f.__qualname__, time.process_time(), 0.0, 0.0])
        else:
            llvm_start[0] = time.process_time()

    def on_end(self, ev):
        if ev.kind == "numba:compile":
            name, t0, nested, llvm = stack.pop()
            dt = time.process_time() - t0
            r = rows.setdefault(name, [0, 0.0, 0.0])
            r[0] += 1
            r[1] += dt - nested
            r[2] += llvm
            if stack:
                stack[-1][2] += dt
        elif stack:
            stack[-1][3] += time.process_time() - llvm_start[0]


event.register("numba:compile", Listener())
event.register("numba:llvm_lock", Listener())
from solver.run import simulate
from solver.scenario import load_scenario

d = load_scenario(sys.argv[1]).model_dump()
d["run"]["distance"] = None
d["run"]["duration"] = 0.01
simulate(d)
print(json.dumps(sorted(([k] + v for k, v in rows.items()), key=lambda r: -r[2])))
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(SCENARIO), help="scenario file")
    parser.add_argument("--top", type=int, default=25, help="functions to list")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as cache:
        # one process: a child of the parallel cold start (solver.compilation) would compile
        # half of the functions where this listener cannot see them
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, VTCD_PARALLEL_COMPILE="0")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        out = subprocess.run([sys.executable, "-c", _PROBE, args.scenario], capture_output=True, text=True, env=env,
                             check=True, timeout=900)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    print(json.dumps({
        "cpu_s": round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 2),
        "compile_cpu_s": round(sum(r[2] for r in rows), 2),
        "llvm_cpu_s": round(sum(r[3] for r in rows), 2),
        "load_average_1min": load,
        "functions": [[r[0], r[1], round(r[2], 2), round(r[3], 2)] for r in rows[:args.top]],
    }, indent=1))


if __name__ == "__main__":
    main()
