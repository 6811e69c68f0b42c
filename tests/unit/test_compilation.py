"""The kernel's declared signatures and the cold compile on two processes (solver.compilation)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from solver import compilation
from solver.assemble import assemble, contact_probe, work_arrays
from solver.kernel import integrator
from solver.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "examples" / "scenarios"


@pytest.mark.parametrize("name", ["paper_cosine_vertical", "paper_c62_loaded", "quickstart", "paper_curve_R1000"])
@pytest.mark.parametrize("creep_law", [None, "fastsim"])
def test_declared_types_are_the_types_of_an_assembled_run(name, creep_law):
    """Passenger car and freight wagon, two creep laws: the Model, the work arrays and the
    contact probe have exactly the declared Numba types (else the precompiled functions
    would not be the ones the run calls)."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    if creep_law:
        scenario = load_scenario(dict(scenario.model_dump(), wheel_rail=dict(scenario.wheel_rail.model_dump(),
                                                                              creep_law=creep_law)))
    m = assemble(scenario).model
    assert numba.typeof(m) == compilation.MODEL
    assert numba.typeof(work_arrays(m)) == compilation.WORK
    assert tuple(numba.typeof(a) for a in contact_probe(m)) == compilation.PROBE


def test_every_model_field_is_declared():
    assert set(compilation.MODEL_FIELD_TYPES) == set(compilation.Model._fields)


_COLD_RUN = r"""
import json, sys
import numpy as np
from numba.core import event
from solver.compilation import compile_kernel
info = compile_kernel(parallel=True)
late = []
class Listener(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        late.append(f.__module__ + "." + f.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Listener())
from solver.run import simulate
from solver.scenario import load_scenario
d = load_scenario(sys.argv[1]).model_dump()
d["run"]["distance"] = None
d["run"]["duration"] = 0.02
d["solver"]["channels"] = ["*"]
r = simulate(d)
np.savez(sys.argv[2], time=r.time, **r.channels)
from solver import compilation as c
entries = {}  # per declared function: cache entries, and whether the declared one is among them
for key, sig in c.SIGNATURES.items():
    d = c.dispatcher(key)
    index = d._cache._cache_file._load_index()
    entries[key[1]] = [len(index), d._cache._index_key(sig, d.targetctx.codegen()) in index]
print(json.dumps({"info": info, "late": late, "entries": entries}))
"""


def test_a_cold_start_compiles_on_two_processes_and_runs_the_same(tmp_path):
    """From an empty cache: the child compiles its group, this process the rest, and the
    run then compiles nothing of the kernel but the run's creep law and freight stand-in
    (kernel variants, compiled when a Model first holds them); every declared signature is
    the one the run used. The channels equal, bit for bit, those of the same run here
    (whose kernel came from the ordinary cache)."""
    scenario = SCENARIOS / "paper_cosine_vertical.toml"
    out = tmp_path / "cold.npz"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    res = subprocess.run([sys.executable, "-c", _COLD_RUN, str(scenario), str(out)], capture_output=True, text=True,
                         env=env, timeout=900, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    report = json.loads(res.stdout.strip().splitlines()[-1])
    assert report["info"]["cold"] and report["info"]["parallel"] and report["info"]["child_ok"], report
    assert report["info"]["errors"] == [], report
    variants = {"solver.kernel.creep.shen_hedrick_elkins", "solver.kernel.system._no_freight_element"}
    assert set(report["late"]) <= variants, report["late"]
    # one cache entry per declared function, the declared one: a declaration that did not
    # match what the run passes would have left a second entry (the run's own)
    assert {name: e for name, e in report["entries"].items() if e != [1, True]} == {}
    assert list((tmp_path / "cache").rglob("*_contact_forces*.nbi")), "the child wrote no cache entry"

    from solver.run import simulate

    d = load_scenario(scenario).model_dump()
    d["run"]["distance"] = None
    d["run"]["duration"] = 0.02
    d["solver"]["channels"] = ["*"]
    here = simulate(d)
    cold = np.load(out)
    assert set(cold.files) == set(here.channels) | {"time"}
    np.testing.assert_array_equal(cold["time"], here.time)
    for name, values in here.channels.items():
        np.testing.assert_array_equal(cold[name], values, err_msg=name)


@pytest.fixture
def compiles(monkeypatch):
    """A cold cache (``is_cached`` False) where compiling a group only records its name:
    the list of the groups compiled, in order."""
    calls = []
    monkeypatch.setattr(compilation, "is_cached", lambda: False)
    monkeypatch.setattr(compilation, "compile_group", calls.append)
    return calls


def test_a_failing_child_leaves_its_group_to_this_process(monkeypatch, compiles):
    monkeypatch.setattr(compilation, "CHILD_COMMAND", (sys.executable, "-c", "raise SystemExit(3)"))
    info = compilation.compile_kernel(parallel=True)
    assert info["cold"] and info["parallel"] and info["child_ok"] is False
    assert compiles == ["own", "child", "advance"]


def test_a_child_past_its_time_is_stopped_and_its_group_compiled_here(monkeypatch, compiles):
    monkeypatch.setattr(compilation, "CHILD_COMMAND", (sys.executable, "-c", "import time; time.sleep(60)"))
    monkeypatch.setattr(compilation, "CHILD_TIMEOUT_S", 0.5)
    info = compilation.compile_kernel(parallel=True)
    assert info["child_ok"] is False and info["seconds"] < 30
    assert compiles == ["own", "child", "advance"]


@pytest.mark.parametrize("why", ["warm", "serial", "env"])
def test_no_child_when_the_cache_is_warm_or_parallel_is_off(monkeypatch, compiles, why):
    def refuse(*args, **kwargs):
        raise AssertionError("a child process was started")

    monkeypatch.setattr(compilation.subprocess, "Popen", refuse)
    monkeypatch.setattr(compilation, "is_cached", lambda: why == "warm")
    if why == "env":
        monkeypatch.setenv(compilation.PARALLEL_ENV, "0")
    info = compilation.compile_kernel(parallel=False if why == "serial" else None)
    assert info["parallel"] is False and info["cold"] is (why != "warm")
    # warm: nothing to do; one process: all of it here, in the same order
    assert compiles == ([] if why == "warm" else ["own", "child", "advance"])


def test_a_process_that_finds_another_compiling_waits_and_then_compiles_nothing(monkeypatch, tmp_path, compiles):
    """The lock in the cache folder: while it is held elsewhere, compile_kernel waits; when
    the holder has filled the cache, it returns without compiling or starting a child."""
    import fcntl
    import threading

    monkeypatch.setattr(compilation.numba.config, "CACHE_DIR", str(tmp_path))
    done = threading.Event()
    monkeypatch.setattr(compilation, "is_cached", done.is_set)
    monkeypatch.setattr(compilation.subprocess, "Popen", lambda *a, **k: pytest.fail("a child was started"))
    result = {}
    with open(tmp_path / "vtcd-compile.lock", "a+") as other:  # another process's lock
        fcntl.flock(other, fcntl.LOCK_EX)
        waiter = threading.Thread(target=lambda: result.update(compilation.compile_kernel(parallel=True)))
        waiter.start()
        waiter.join(0.5)
        assert waiter.is_alive(), "compile_kernel did not wait for the lock"
        done.set()  # the other process has written the cache
        fcntl.flock(other, fcntl.LOCK_UN)
    waiter.join(10)
    assert not waiter.is_alive()
    assert result["cold"] and result["waited_s"] >= 0.4 and result["parallel"] is False
    assert compiles == []


def test_the_cache_check_sees_the_time_loop_once_it_is_compiled():
    from solver.run import simulate

    d = load_scenario(SCENARIOS / "quickstart.toml").model_dump()
    d["run"]["distance"] = None
    d["run"]["duration"] = 0.002
    simulate(d)
    assert integrator.advance.signatures == [compilation.SIGNATURES[(integrator, "advance")]]
    assert compilation.is_cached()


def test_the_child_stops_when_its_parent_dies(tmp_path):
    """A run killed during a cold compile leaves no child compiling on for nobody."""
    import signal
    import time

    parent = subprocess.Popen(
        [sys.executable, "-c", "import subprocess, sys, time\n"
         "p = subprocess.Popen([sys.executable, '-m', 'solver.compilation', 'child'])\n"
         "print(p.pid, flush=True)\ntime.sleep(120)\n"],
        stdout=subprocess.PIPE, text=True, env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)))
    child_pid = int(parent.stdout.readline())
    time.sleep(1.0)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and _running(child_pid):
        time.sleep(0.2)
    if _running(child_pid):
        os.kill(child_pid, signal.SIGKILL)
        pytest.fail("the compile child outlived its parent by 60 s")


def _running(pid: int) -> bool:
    """Whether the process exists and is not a zombie (an orphan's zombie waits for a
    reaper that a container's first process may never be)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "\nState:\tZ" not in status


def test_a_file_system_without_locks_does_not_hold_up_the_compile(monkeypatch, tmp_path, compiles):
    """flock failing with anything but 'held elsewhere' (ENOLCK on some network file
    systems) means no lock, at once, not a wait for one."""
    import errno
    import fcntl
    import time

    def no_locks(fh, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(compilation.numba.config, "CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(fcntl, "flock", no_locks)
    t0 = time.monotonic()
    info = compilation.compile_kernel(parallel=False)
    assert time.monotonic() - t0 < 5 and info["waited_s"] < 5
    assert compiles == ["own", "child", "advance"]


def test_a_stale_declaration_warns_and_leaves_the_compile_to_the_run(monkeypatch):
    """A kernel function whose declared argument types no longer fit it (here: too few)
    fails to compile up front; compile_kernel warns, names it, and returns, so that the
    run compiles it on its way instead of failing."""
    from solver.kernel import system

    signatures = dict(compilation.SIGNATURES)
    signatures[(system, "_elements")] = (compilation.MODEL,)
    signatures[(integrator, "advance")] = (compilation.F8,)
    monkeypatch.setattr(compilation, "SIGNATURES", signatures)
    monkeypatch.setattr(compilation, "GROUPS", {"own": ((system, "_elements"),), "child": ()})
    monkeypatch.setattr(compilation, "is_cached", lambda: False)
    with pytest.warns(RuntimeWarning, match="no longer match"):
        info = compilation.compile_kernel(parallel=False)
    assert [e.split(":")[0] for e in info["errors"]] == ["own", "advance"]
