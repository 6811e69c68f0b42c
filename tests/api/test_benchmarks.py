"""The service's benchmarks run as users run them (small sizes): their JSON holds what they
promise. No timing is asserted here (performance lives in benchmarks/ and docs/)."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.api.conftest import REPO


def _run(args: list[str], timeout: float) -> dict:
    res = subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return json.loads(res.stdout)


def test_load_benchmark_loses_no_job_and_reports_its_percentiles(warm_jit):
    """benchmarks/load.py on its own gateway: 24 jobs from 6 clients, 2 streamed, with the
    probe job: every job reaches a final state and the report carries the latency
    percentiles and chunk delays of the issue's load test."""
    out = _run(["benchmarks/load.py", "--jobs", "24", "--clients", "6", "--streams", "2", "--workers", "1"], 300)
    assert out["lost"] == 0
    assert out["final_states"] == {"succeeded": 25}  # the 24 jobs and the probe
    assert out["submit_latency_ms"]["n"] == 24
    lat = out["submit_latency_ms"]
    assert 0 < lat["p50"] <= lat["p90"] <= lat["p99"] <= lat["max"]
    assert out["chunk_delay_ms"]["n"] > 0  # the streamed jobs and the probe delivered live chunks
    assert out["gateway_cpu_ms_per_submission"] > 0
    assert out["gateway_log_level"] == "info"  # as vtcd serve runs by default: an access-log line per request


def test_submission_cost_benchmark_submits_through_the_app():
    out = _run(["benchmarks/submission_cost.py", "--n", "50"], 120)
    assert out["submissions"] == 50 and out["cpu_ms_per_submission"] > 0
