"""Load test of the job service on loopback: N jobs of a short scenario by C clients.

Starts its own gateway (``python -m server``, temporary data dir) unless ``--url`` is
given, submits ``--jobs`` jobs (default 200) from ``--clients`` concurrent clients
(default 20), streams ``--streams`` of them over WebSocket while the workers are busy,
waits until every job is final, and prints JSON:

    {"jobs", "clients", "arrival", "offered_rate_per_s", "workers", "final_states": {status: count},
     "lost": n, "submit_latency_ms": {"p50", "p90", "p99", "max"}, "submissions_per_s",
     "client_cpu_ms_per_submission", "gateway_cpu_ms_per_submission",
     "probe_job", "chunk_delay_ms": {"n", "p50", "p99", "max"},
     "chunk_delay_during_submissions_ms": {...}, "wall_s", "gateway_log_level"}

Two arrival patterns (``--rate``):

* closed loop (default): every client submits its next job as soon as the last one is
  answered. Twenty requests are always in flight, so by Little's law the latency is
  ``clients / throughput``: this measures how many submissions per second the gateway
  takes, not what a user waits at a given load.
* open loop (``--rate R``): submissions arrive as one Poisson stream of R per second (the
  i-th arrival sent by client i mod C), whatever the answers do. The latency counts from the moment a
  submission was due, so a client that falls behind adds its lag (no coordinated
  omission).

``chunk_delay_ms`` is the time from a worker having computed a chunk (the frame's
``computed_at``) to a streaming client having received it; only chunks computed after
the client connected count (earlier ones are replays). Before the submissions, a probe
job (the same run, 60 m long) is queued and streamed, and the submissions start once its
first chunk has arrived: so some chunks are always computed while the submissions go in,
and ``chunk_delay_during_submissions_ms`` reports those alone (the worst case; without the
probe whether any streamed chunk met the burst was chance). ``--no-probe`` leaves it
out. Goals (issue 5): submission p99
under 50 ms while the workers are busy, chunk delay under 200 ms.

The submitters are a few lines of HTTP/1.1 over keep-alive connections (:class:`PostPool`):
a load generator shares the two cores with the gateway and its latency includes its own
event loop's turn, so it must cost little next to the server. httpx's client cost 4-7 ms
of CPU per request here and aiohttp's 1.1-2 ms, against the gateway's 0.9-1.9 ms per
submission (docs/service.md). ``client_cpu_ms_per_submission`` is the submitters' process
alone: the streaming clients run in a process of their own (:class:`StreamClients`).

The gateway it starts runs as ``vtcd serve`` does by default, at log level ``info``: uvicorn
writes an access-log line per request (0-0.3 ms of gateway CPU each here, 0.13 ms on
average over five alternating pairs, about a fifth of a submission; docs/service.md), to
``gateway.log`` in the temporary data dir. The data dir
is removed afterwards, unless the run failed (its path is printed then).
``--gateway-log-level warning`` leaves the access log out (the setting of the runs before
2026-12-24).

Usage: python benchmarks/load.py [--jobs 200] [--clients 20] [--rate R] [--workers N] [--streams 10]
                                 [--gateway-log-level info] [--url URL --token T]
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import json
import multiprocessing
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import numpy as np
import websockets

ROOT = Path(__file__).resolve().parent.parent
# 0.225 s of the quickstart run (10 m at 160 km/h), carbody channels only: a short job.
JOB = {"preset": "quickstart", "overrides": {"run": {"distance": 10.0}, "solver": {"channels": ["carbody.*"]}}}
# The probe: 1.35 s of the same run (60 m), streamed while the submissions go in, in
# chunks of 0.02 s (the default 0.1 s): the burst of 200 submissions can be over in
# 0.12 s, and with 0.1 s chunks it met no chunk in one of two runs (2026-12-24).
PROBE_JOB = {"preset": "quickstart", "overrides": {"run": {"distance": 60.0}, "solver": {"channels": ["carbody.*"], "chunk_duration": 0.02}}}
FINAL = {"succeeded", "failed", "cancelled", "interrupted"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _process_cpu_s(pid: int | None) -> float | None:
    """User + system CPU seconds of one process (its threads, not its children); Linux only."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, TypeError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _pct(values, qs=(50, 90, 99)) -> dict:
    if not values:
        return {"n": 0}
    a = np.asarray(values) * 1e3
    out = {f"p{q}": round(float(np.percentile(a, q)), 2) for q in qs}
    out.update(n=len(values), max=round(float(a.max()), 2))
    return out


class PostPool:
    """``n`` keep-alive HTTP/1.1 connections to ``url`` for POSTs of JSON (a request waits
    for a free connection). Only what this benchmark needs: a Content-Length response."""

    def __init__(self, url: str, n: int, headers: dict):
        u = urlsplit(url)
        if u.scheme != "http":
            raise SystemExit(f"--url {url!r}: this benchmark speaks plain http:// only (loopback)")
        self.host, self.port = u.hostname, u.port or 80
        extra = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
        self._head = f"Host: {self.host}:{self.port}\r\nContent-Type: application/json\r\n{extra}".encode()
        self._n = n
        self._free: asyncio.Queue = asyncio.Queue()
        self._all: list = []

    async def __aenter__(self):
        for _ in range(self._n):
            conn = await asyncio.open_connection(self.host, self.port)
            self._all.append(conn)
            self._free.put_nowait(conn)
        return self

    async def __aexit__(self, *exc):
        for _, writer in self._all:
            writer.close()

    async def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        """(status, body) of one POST."""
        reader, writer = await self._free.get()
        try:
            writer.write(b"POST %s HTTP/1.1\r\n%sContent-Length: %d\r\n\r\n%s"
                         % (path.encode(), self._head, len(body), body))
            head = await reader.readuntil(b"\r\n\r\n")
            status = int(head[9:12])
            lower = head.lower()
            at = lower.index(b"\r\ncontent-length:") + 17
            length = int(lower[at:lower.index(b"\r\n", at)])
            return status, await reader.readexactly(length)
        finally:
            self._free.put_nowait((reader, writer))


class StreamClients:
    """The streaming clients, in a process of their own: they stand for other users than
    the submitters. In one event loop with the submitters a chunk waited for up to 20
    submission responses to be handled first; on a thread of the submitters' process
    they still shared its GIL, so every WebSocket handshake and frame they handled held
    back the submitters' loop and counted in the submission latency (the streams cost the
    client 0.1-0.25 ms of CPU per submission).

    :meth:`follow` is cheap (a message to that process); :meth:`finish` returns
    ``{kind: [(computed_at, delay) [s], ...]}`` of the live frames of every followed job.
    """

    def __init__(self, url: str, headers: dict):
        ctx = multiprocessing.get_context("spawn")
        self._orders, self._results = ctx.Queue(), ctx.Queue()
        self.live = ctx.Event()  # set at the first live frame of a job followed as "probe"
        self._proc = ctx.Process(target=_stream_process, args=(url, headers, self._orders, self._results, self.live),
                                 name="stream-clients", daemon=True)
        self._proc.start()
        self._n = 0

    def follow(self, job_id: str, kind: str = "job") -> None:
        self._orders.put(("follow", job_id, kind))
        self._n += 1

    async def finish(self, cancel: bool) -> dict:
        self._orders.put(("finish", cancel))
        out = await asyncio.to_thread(self._results.get, True, 600)
        await asyncio.to_thread(self._proc.join, 10)
        return out

    def __len__(self) -> int:
        return self._n


def _stream_process(url: str, headers: dict, orders, results, live) -> None:
    """The streaming clients' process: follow jobs as ordered until "finish"."""
    gc.collect()
    gc.freeze()

    async def main() -> dict:
        delays: dict[str, list] = {}
        tasks = []
        while True:
            order = await asyncio.to_thread(orders.get)
            if order[0] == "finish":
                for t in tasks if order[1] else ():
                    t.cancel()
                await asyncio.gather(*tasks, return_exceptions=True)
                return delays
            _, job_id, kind = order
            tasks.append(asyncio.create_task(_stream(url, job_id, headers, delays.setdefault(kind, []),
                                                     live if kind == "probe" else None)))

    results.put(asyncio.run(main()))


async def _stream(url: str, job_id: str, headers: dict, delays: list, live=None) -> None:
    """Receive a job's frames; append (computed_at, delay) [s] of each live one."""
    connected = time.time()
    async with websockets.connect(f"{url.replace('http', 'ws')}/api/jobs/{job_id}/stream",
                                  additional_headers=headers, max_size=None) as ws:
        async for msg in ws:
            now = time.time()
            if isinstance(msg, str):
                return
            (hl,) = struct.unpack(">I", msg[:4])
            header = json.loads(msg[4:4 + hl])
            if header["computed_at"] > connected:
                delays.append((header["computed_at"], now - header["computed_at"]))
                if live is not None:
                    live.set()


async def run(url: str, token: str | None, n_jobs: int, n_clients: int, n_streams: int,
              rate: float | None = None, seed: int = 1, wait: bool = True, gateway_pid: int | None = None,
              probe: bool = True) -> dict:
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    latencies: list[float] = []
    ids: list[str] = []
    streams = StreamClients(url, headers)
    counter = iter(range(n_jobs))
    body = json.dumps(JOB).encode()
    rng = np.random.default_rng(seed)
    # This client is part of the measurement: a full garbage collection over the ~200k
    # objects its imports left (httpx, websockets, numpy) stalls every request in flight.
    gc.collect()
    gc.freeze()
    cpu0, gateway_cpu0 = time.process_time(), _process_cpu_s(gateway_pid)
    async with PostPool(url, n_clients, headers) as pool:
        async def submit(i: int, due: float) -> None:
            code, text = await pool.post("/api/jobs", body)
            latencies.append(time.perf_counter() - due)
            if code != 201:
                raise RuntimeError(f"submission {i}: HTTP {code}: {text[:300]!r}")
            ids.append(json.loads(text)["id"])
            # Stream every k-th job; it is queued behind others, so its chunks are live.
            if len(streams) < n_streams and i % max(1, n_jobs // max(1, n_streams)) == 0:
                streams.follow(ids[-1])

        async def closed_loop_client() -> None:
            for i in counter:
                await submit(i, time.perf_counter())

        async def open_loop_client(offsets: np.ndarray, first: int, start: float) -> None:
            pending = []
            for k, offset in enumerate(offsets):
                due = start + offset
                await asyncio.sleep(max(0.0, due - time.perf_counter()))
                pending.append(asyncio.create_task(submit(first + k * n_clients, due)))
            await asyncio.gather(*pending)

        probe_id = None
        if probe:
            # The probe job runs first and is streamed from its first chunk; the
            # submissions start once a chunk has arrived, so its chunks are computed
            # during the submissions by construction (the worst case for the delay).
            code, text = await pool.post("/api/jobs", json.dumps(PROBE_JOB).encode())
            if code != 201:
                raise RuntimeError(f"probe job: HTTP {code}: {text[:300]!r}")
            probe_id = json.loads(text)["id"]
            streams.follow(probe_id, "probe")
            if not await asyncio.to_thread(streams.live.wait, 120):
                raise RuntimeError("the probe job sent no chunk within 120 s")
        burst_start = time.time()
        t0 = time.perf_counter()
        if rate is None:
            await asyncio.gather(*(closed_loop_client() for _ in range(n_clients)))
        else:
            # One Poisson stream of `rate` in all, its i-th arrival sent by client i mod C
            # (a stream per client, each with its share of the jobs, ran out unevenly: the
            # last arrivals came at a falling rate, about half the offered one on average).
            due = np.cumsum(rng.exponential(1.0 / rate, size=n_jobs))
            start = time.perf_counter()
            await asyncio.gather(*(open_loop_client(due[c::n_clients], c, start) for c in range(n_clients)))
        submit_wall = time.perf_counter() - t0
        burst_end = time.time()
        client_cpu = time.process_time() - cpu0
        gateway_cpu = _process_cpu_s(gateway_pid)
        if gateway_cpu is not None and gateway_cpu0 is not None:
            gateway_cpu -= gateway_cpu0
        async with httpx.AsyncClient(base_url=url, headers=headers, timeout=30) as client:
            states: dict[str, str] = {}
            wanted = set(ids) | ({probe_id} if probe_id else set())
            while wait and len(states) < len(wanted):
                page, offset = [], 0
                while True:
                    r = (await client.get("/api/jobs", params={"limit": 500, "offset": offset})).json()
                    page += r["items"]
                    offset += 500
                    if offset >= r["total"]:
                        break
                states = {j["id"]: j["status"] for j in page if j["id"] in wanted and j["status"] in FINAL}
                await asyncio.sleep(0.5)
        wall = time.perf_counter() - t0
        followed = await streams.finish(cancel=not wait)
    delays, probe_delays = followed.get("job", []), followed.get("probe", [])
    counts: dict[str, int] = {}
    for s in states.values():
        counts[s] = counts.get(s, 0) + 1
    return {"jobs": n_jobs, "clients": n_clients, "arrival": "closed loop" if rate is None else "open loop (Poisson)",
            "offered_rate_per_s": rate, "final_states": counts,
            "probe_job": probe_id is not None,
            "lost": len(wanted) - len(states) if wait else None,
            "submit_latency_ms": _pct(latencies), "submissions_per_s": round(n_jobs / submit_wall, 1),
            "client_cpu_ms_per_submission": round(client_cpu / n_jobs * 1e3, 2),
            # Gateway process only (not its solver workers), during the submissions; null
            # when the benchmark did not start the gateway itself (--url).
            "gateway_cpu_ms_per_submission": None if gateway_cpu is None else round(gateway_cpu / n_jobs * 1e3, 2),
            "chunk_delay_ms": _pct([d for _, d in delays + probe_delays]),
            "chunk_delay_during_submissions_ms": _pct([d for t, d in probe_delays if burst_start <= t <= burst_end]),
            "wall_s": round(wall, 2)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=200)
    p.add_argument("--clients", type=int, default=20)
    p.add_argument("--streams", type=int, default=10)
    p.add_argument("--rate", type=float, default=None,
                   help="open loop: submissions per second in all (Poisson); default: closed loop")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--no-wait", action="store_true",
                   help="stop after the submissions (latency only; no final states, lost = null)")
    p.add_argument("--no-probe", action="store_true",
                   help="no probe job (by default one longer job is streamed from before the submissions start)")
    p.add_argument("--gateway-log-level", default="info", choices=["debug", "info", "warning", "error"],
                   help="log level of the gateway started here (info, the default of vtcd serve, logs every request)")
    p.add_argument("--url")
    p.add_argument("--token")
    a = p.parse_args()
    proc = None
    if a.url is None:
        port = _free_port()
        a.url = f"http://127.0.0.1:{port}"
        data = tempfile.mkdtemp(prefix="vtcd-load-")
        cmd = [sys.executable, "-m", "server", "--port", str(port), "--data-dir", data]
        if a.workers:
            cmd += ["--workers", str(a.workers)]
        env = dict(os.environ, VTCD_LOG_LEVEL=a.gateway_log_level, VTCD_MAX_QUEUE=str(max(1000, a.jobs)))
        env.pop("VTCD_API_TOKEN", None)
        log = open(Path(data) / "gateway.log", "w")
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
        t_end = time.monotonic() + 180
        while time.monotonic() < t_end:
            try:
                if httpx.get(f"{a.url}/health", timeout=2).json()["ready"]:
                    break
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.2)
        else:
            proc.kill()
            raise SystemExit(f"server did not become ready (its log: {data}/gateway.log)")
    ok = False
    try:
        out = asyncio.run(run(a.url, a.token, a.jobs, a.clients, a.streams, a.rate, wait=not a.no_wait,
                              gateway_pid=proc.pid if proc is not None else None, probe=not a.no_probe))
        out["workers"] = httpx.get(f"{a.url}/health", timeout=5).json()["workers"]
        if proc is not None:
            out["gateway_log_level"] = a.gateway_log_level
        print(json.dumps(out, indent=2))
        ok = True
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(30)
            log.close()
            if ok:
                shutil.rmtree(data, ignore_errors=True)
            else:
                print(f"the gateway's data dir and log are kept in {data}", file=sys.stderr)


if __name__ == "__main__":
    main()
