"""Load benchmark of the service over HTTP: a real uvicorn, load generators on loopback.

Run from the repository root (by hand; it is not part of the test suite):

    PYTHONPATH=. .venv/bin/python bench/load.py                  # every scenario, 2 workers
    PYTHONPATH=. .venv/bin/python bench/load.py --workers 1      # one uvicorn process
    PYTHONPATH=. .venv/bin/python bench/load.py --profile        # + py-spy of POST /v1/plans
    PYTHONPATH=. .venv/bin/python bench/load.py --duration 3 --scenarios plans,open  # quick

It migrates a fresh SQLite file in a temporary directory (or ``--database-url``), creates an
integration and a clinician key with ``gsfixator keys create``, starts ``gsfixator serve
--workers N`` with keys required on a free 127.0.0.1 port, and then, in one run, measures
each scenario for ``--duration`` seconds (at most ``--max-requests`` requests):

- closed loop, ``--clients`` keep-alive connections that each send the next request when the
  last is answered: ``GET /livez`` (the trivial endpoint of the same app), ``POST /v1/plans``
  (every body differs: patient, offsets; no cache could help) with the uncertainty's
  ``--uncertainty-trials`` Monte Carlo trials (1000, the service's default) and with it off
  (``uncertainty_trials: 0``), the same with an ``Idempotency-Key`` each, and
  ``GET /v1/plans/{id}/schedule`` with ``Accept: text/html``
  (rotating over stored plans);
- open loop: ``POST /v1/plans`` offered at ``--rate`` plans/s as Poisson arrivals (exponential
  gaps drawn in advance), each sent at its scheduled time whatever is still unanswered, its
  latency measured from that scheduled time, not from when it could be sent (so a server or
  generator that falls behind shows in the figures instead of slowing the offered load).

It prints requests/s (every answer, a 503 ``overloaded`` refusal too), planned plans/s (the
201 answers alone) of the plan scenarios, p50/p99 latency and errors of each, the closed-loop
ones with their ratio to ``/livez``, the open loop with the generator's own send lag, then the
targets, judged on the plans planned (>= 200 planned plans/s with 16 closed-loop clients; p99
of the 201 answers < 50 ms open loop at ``--rate``, every request planned). A closed-loop
client answered 503 waits its ``Retry-After`` before its next request, as docs/api.md asks of
clients; an open-loop arrival refused is not sent again.

The closed-loop generator is ``wrk`` (``apt-get install wrk``; Lua scripts vary the bodies) or,
when it is missing (or ``--client python``), a small asyncio HTTP/1.1 client in this process,
which costs the server more of the machine's two cores. wrk cannot offer an open loop: that one
is always the asyncio client, which sends at most ``--rate`` times ``--duration`` requests and
stops waiting ``--open-grace`` seconds after the last is due. ``--profile`` samples the server
with py-spy (``pip install py-spy``; ``--gil``: only the thread holding the GIL, i.e. where
the Python time goes) during an extra POST run and prints the share of samples in each part of
the work. Only loopback addresses are used; every wait is bounded and the server is stopped at
the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import platform
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from service.examples import PAPER_CORRECTION
from tests.service import procs
from tests.service.fakes import example_request

#: The targets at 16 concurrent clients on this 2-core machine.
TARGET_PLANS_PER_S = 200.0
TARGET_P99_MS = 50.0

#: Lua shared by the wrk scenarios: a request per call, a JSON line of results at the end.
_WRK_COMMON = r"""
-- tid (set by setup) and statuses (read by done) are globals of each thread's Lua state
local threads = {}
local counter = 0
local limit = 0
local done_requests = 0
statuses = {}

function setup(thread)
  table.insert(threads, thread)
  thread:set("tid", #threads)
end

function init(args)
  key = args[1]
  limit = tonumber(args[2])
  extra = args[3]
  nonce = args[4]
  math.randomseed(tonumber(string.sub(nonce, 1, 6), 16) + tid)
end

-- A 503's Retry-After is honoured as a client should (docs/api.md): the Lua state is the
-- thread's, not the connection's, so the waits owed are counted and the next delay() of the
-- thread pays one (the connection whose response comes next, near enough).
local waits = {}

function response(status, headers, body)
  done_requests = done_requests + 1
  statuses[status] = (statuses[status] or 0) + 1
  if status == 503 then
    for name, value in pairs(headers) do  -- header names as sent: any case
      if string.lower(name) == "retry-after" then
        table.insert(waits, 1000 * (tonumber(value) or 1))
      end
    end
  end
  if limit > 0 and done_requests >= limit then
    wrk.thread:stop()
  end
end

function delay()
  if #waits > 0 then return table.remove(waits, 1) end
  return 0
end

function done(summary, latency, requests)
  local merged = {}
  for _, thread in ipairs(threads) do
    local s = thread:get("statuses")
    for code, n in pairs(s) do
      merged[tostring(code)] = (merged[tostring(code)] or 0) + n
    end
  end
  local parts = {}
  for code, n in pairs(merged) do table.insert(parts, string.format('"%s":%d', code, n)) end
  io.write(string.format(
    'WRK_RESULT {"requests":%d,"duration_us":%d,"p50_us":%d,"p99_us":%d,"max_us":%d,' ..
    '"mean_us":%f,"errors":{"connect":%d,"read":%d,"write":%d,"status":%d,"timeout":%d},' ..
    '"statuses":{%s}}\n',
    summary.requests, summary.duration, latency:percentile(50), latency:percentile(99),
    latency.max, latency.mean, summary.errors.connect, summary.errors.read,
    summary.errors.write, summary.errors.status, summary.errors.timeout,
    table.concat(parts, ",")))
end
"""

_WRK_GET = r"""
function request()
  counter = counter + 1
  local headers = {}
  if key ~= "-" then headers["Authorization"] = "Bearer " .. key end
  local path = wrk.path
  if extra ~= nil and extra ~= "-" then
    headers["Accept"] = "text/html"
    local ids = {}
    for id in string.gmatch(extra, "[^,]+") do table.insert(ids, id) end
    path = "/v1/plans/" .. ids[(counter + tid) % #ids + 1] .. "/schedule"
  end
  return wrk.format("GET", path, headers)
end
"""

_WRK_POST = r"""
local template = %s
function request()
  counter = counter + 1
  local body = string.format(template, nonce, tid, counter,
    -25.9 + math.random() * 2 - 1, -17.0 + math.random() * 2 - 1, 2.1 + math.random() - 0.5)
  local headers = {["Content-Type"] = "application/json", ["Authorization"] = "Bearer " .. key}
  if extra == "idempotent" then
    headers["Idempotency-Key"] = string.format("load-%%s-%%d-%%d", nonce, tid, counter)
  end
  return wrk.format("POST", "/v1/plans", headers, body)
end
"""


def _lua_string(text: str) -> str:
    return "[==[" + text + "]==]"


#: Monte Carlo trials of each plan's uncertainty (``--uncertainty-trials``; 0 turns it off).
UNCERTAINTY_TRIALS = 1000


def plan_correction(steps: int, trials: int | None = None) -> dict[str, Any]:
    """The correction of every benchmark plan: the paper's Example 1 in ``steps`` adjustments,
    with the overrides its small rings need (``PAPER_CORRECTION``), and ``trials`` Monte Carlo
    trials of its uncertainty (``UNCERTAINTY_TRIALS`` when ``None``)."""
    trials = UNCERTAINTY_TRIALS if trials is None else trials
    return {**PAPER_CORRECTION, "steps": steps, "uncertainty_trials": trials}


def plan_template(steps: int, trials: int | None = None) -> str:
    """Example 1 as a format string: patient (run, thread, counter) and e_x, e_y, e_z vary."""
    body = example_request(patient_ref="MRN-load-{run}-{tid}-{n}")
    body["measurements"].update(e_x_mm=0.0, e_y_mm=0.0, e_z_mm=0.0)
    body["correction"] = plan_correction(steps, trials)
    text = json.dumps(body, separators=(",", ":")).replace("%", "%%")
    text = text.replace("{run}-{tid}-{n}", "%s-%d-%d")
    for name in ("e_x_mm", "e_y_mm", "e_z_mm"):
        text = text.replace(f'"{name}":0.0', f'"{name}":%.3f')
    return text


@dataclass
class Result:
    """One scenario's measurements."""

    name: str
    requests: int
    seconds: float
    p50_ms: float
    p99_ms: float
    max_ms: float
    statuses: dict[str, int] = field(default_factory=dict)
    errors: int = 0
    worker_cpu_s: list[float] = field(default_factory=list)
    bound: bool = False
    #: Open loop only: the offered rate, the requests scheduled, the generator's lag (p50,
    #: p99, max ms it woke up after a request's scheduled time), the most connections open at
    #: once, the requests that waited for one, and those unanswered when the wait ended.
    offered_rps: float | None = None
    scheduled: int = 0
    lag_ms: tuple[float, float, float] = (0.0, 0.0, 0.0)
    connections: int = 0
    waited: int = 0
    unanswered: int = 0
    #: Open loop only: p50, p99, max latency (ms) of the answers of each status.
    by_status_ms: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    @property
    def rps(self) -> float:
        """Answers per second, whatever their status (503 refusals included)."""
        return self.requests / self.seconds if self.seconds > 0 else 0.0

    @property
    def planned(self) -> int:
        """Answers that planned and stored a plan (201); a 503 ``overloaded`` planned none."""
        return self.statuses.get("201", 0)

    @property
    def planned_per_s(self) -> float:
        """Plans planned per second (201 answers only): what the plans/s targets are about."""
        return self.planned / self.seconds if self.seconds > 0 else 0.0

    @property
    def plans(self) -> bool:
        """Whether the scenario creates plans (its planned/s is a figure, not a dash)."""
        return self.name.startswith("POST /v1/plans")

    @property
    def cpu(self) -> str:
        """Server CPU seconds per worker, and per request in ms (the least noisy figure on a
        shared machine)."""
        per_worker = " + ".join(f"{c:.1f}" for c in self.worker_cpu_s)
        if not self.requests or not self.worker_cpu_s:
            return per_worker
        return f"{per_worker} ({1e3 * sum(self.worker_cpu_s) / self.requests:.2f} ms/req)"


@dataclass
class Scenario:
    name: str
    method: str
    path: str
    key: str
    extra: str = "-"
    open_loop: bool = False
    #: POST scenarios: Monte Carlo trials of each plan's uncertainty (None: --uncertainty-trials)
    trials: int | None = None
    # for the Python client: (client number, request number) -> body, headers, path
    body: Callable[[int, int], bytes] | None = None
    headers: Callable[[int, int], dict[str, str]] | None = None
    path_for: Callable[[int, int], str] | None = None


# --- the wrk load generator ----------------------------------------------------------------


def run_wrk(
    scenario: Scenario, port: int, args: argparse.Namespace, directory: Path, steps: int
) -> Result:
    if scenario.method == "POST":
        script = _WRK_COMMON + _WRK_POST % _lua_string(plan_template(steps, scenario.trials))
    else:
        script = _WRK_COMMON + _WRK_GET
    path = directory / f"{scenario.name.replace(' ', '_').replace('/', '_')}.lua"
    path.write_text(script)
    threads = min(2, args.clients)
    per_thread = -(-args.max_requests // threads)
    command = [
        "wrk",
        f"-t{threads}",
        f"-c{args.clients}",
        f"-d{args.duration}s",
        "--timeout",
        "10s",
        "-s",
        str(path),
        f"http://{procs.LOOPBACK}:{port}{scenario.path}",
        "--",
        scenario.key,
        str(per_thread),
        scenario.extra,
        os.urandom(8).hex(),  # a nonce: no two runs send the same body or Idempotency-Key
    ]
    done = subprocess.run(
        command, capture_output=True, text=True, timeout=args.duration + 60, check=False
    )
    match = re.search(r"WRK_RESULT (\{.*\})", done.stdout)
    if match is None:
        raise RuntimeError(f"wrk gave no result:\n{done.stdout}\n{done.stderr}")
    data = json.loads(match.group(1))
    errors = sum(data["errors"][k] for k in ("connect", "read", "write", "timeout"))
    return Result(
        scenario.name,
        int(data["requests"]),
        data["duration_us"] / 1e6,
        data["p50_us"] / 1e3,
        data["p99_us"] / 1e3,
        data["max_us"] / 1e3,
        {k: int(v) for k, v in data["statuses"].items()},
        errors,
    )


# --- the Python load generator (asyncio, keep-alive HTTP/1.1) --------------------------------


def _request_bytes(scenario: Scenario, port: int, number: int, n: int) -> bytes:
    """The whole HTTP/1.1 request of the ``n``-th request of client ``number``."""
    body = scenario.body(number, n) if scenario.body else b""
    headers = {"Host": f"{procs.LOOPBACK}:{port}", "Content-Length": str(len(body))}
    if scenario.headers:
        headers.update(scenario.headers(number, n))
    path = scenario.path_for(number, n) if scenario.path_for else scenario.path
    head = f"{scenario.method} {path} HTTP/1.1\r\n"
    head += "".join(f"{k}: {v}\r\n" for k, v in headers.items()) + "\r\n"
    return head.encode("latin-1") + body


async def _read_response(reader: asyncio.StreamReader) -> tuple[str, float]:
    """Read one response (status line, headers, a Content-Length body); its status and its
    ``Retry-After``, s (0 when absent)."""
    status_line = await reader.readline()
    if not status_line:
        raise asyncio.IncompleteReadError(b"", None)
    length = 0
    retry_after_s = 0.0
    while True:
        line = await reader.readline()
        if line in (b"\r\n", b""):
            break
        name, _, value = line.decode("latin-1").partition(":")
        if name.strip().lower() == "content-length":
            length = int(value)
        elif name.strip().lower() == "retry-after":
            retry_after_s = float(value)
    await reader.readexactly(length)
    parts = status_line.split()
    return (parts[1].decode() if len(parts) > 1 else "?"), retry_after_s


async def _one_client(
    number: int,
    scenario: Scenario,
    port: int,
    deadline: float,
    budget: list[int],
    latencies: list[float],
    statuses: Counter[str],
    errors: list[int],
) -> None:
    reader, writer = await asyncio.open_connection(procs.LOOPBACK, port)
    n = 0
    try:
        while time.monotonic() < deadline and budget[0] > 0:
            budget[0] -= 1
            n += 1
            message = _request_bytes(scenario, port, number, n)
            started = time.perf_counter()
            writer.write(message)
            await writer.drain()
            status, retry_after_s = await _read_response(reader)
            latencies.append(time.perf_counter() - started)
            statuses[status] += 1
            if status == "503" and retry_after_s > 0:  # as docs/api.md asks of a client
                await asyncio.sleep(min(retry_after_s, max(0.0, deadline - time.monotonic())))
    except (OSError, asyncio.IncompleteReadError):
        errors[0] += 1
    finally:
        writer.close()


def run_python(scenario: Scenario, port: int, args: argparse.Namespace) -> Result:
    latencies: list[float] = []
    statuses: Counter[str] = Counter()
    errors = [0]
    budget = [args.max_requests]

    async def main() -> float:
        started = time.monotonic()
        deadline = started + args.duration
        await asyncio.wait_for(
            asyncio.gather(
                *(
                    _one_client(i, scenario, port, deadline, budget, latencies, statuses, errors)
                    for i in range(args.clients)
                )
            ),
            timeout=args.duration + 60,
        )
        return time.monotonic() - started

    seconds = asyncio.run(main())
    latencies.sort()

    def pct(q: float) -> float:
        return 1e3 * latencies[min(len(latencies) - 1, int(q * len(latencies)))] if latencies else 0

    return Result(
        scenario.name, len(latencies), seconds, pct(0.50), pct(0.99), pct(1.0), dict(statuses),
        errors[0],
    )  # fmt: skip


# --- the open-loop generator (Poisson arrivals, latency from the scheduled time) -------------


def poisson_schedule(rate: float, duration: float, limit: int, seed: int) -> list[float]:
    """Arrival times (s from the start) of a Poisson process of ``rate`` per second over
    ``duration`` seconds, at most ``limit`` of them: exponential gaps of mean ``1 / rate``."""
    rng = random.Random(seed)
    times: list[float] = []
    at = rng.expovariate(rate)
    while at < duration and len(times) < limit:
        times.append(at)
        at += rng.expovariate(rate)
    return times


def _percentiles(values: Sequence[float]) -> tuple[float, float, float]:
    """p50, p99 and max of ``values`` (seconds) in milliseconds (nearest rank)."""
    if not values:
        return (0.0, 0.0, 0.0)
    ordered = sorted(values)

    def rank(q: float) -> float:
        return 1e3 * ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]

    return (rank(0.50), rank(0.99), 1e3 * ordered[-1])


def run_open(scenario: Scenario, port: int, args: argparse.Namespace) -> Result:
    """Offer ``scenario`` at ``args.rate`` requests/s as Poisson arrivals (open loop).

    Each request is sent at its scheduled time on the longest-idle keep-alive connection, or a
    new one (at most ``args.open_connections`` open at once; past that a request waits for one,
    and the wait counts). Its latency runs from the scheduled time to the end of the answer, so
    time lost anywhere, the generator's included, is in the figures; the generator's own lag
    (how late it woke up for each request) is reported beside them. The wait ends
    ``args.open_grace`` seconds after the last request was due; the requests unanswered then
    are counted apart."""
    limit = min(args.max_requests, max(1, int(args.rate * args.duration * 2)))
    schedule = poisson_schedule(args.rate, args.duration, limit, seed=args.seed)
    latencies: list[float] = []
    lags: list[float] = []
    statuses: Counter[str] = Counter()
    of_status: dict[str, list[float]] = {}
    errors = [0]
    # Idle connections, the longest idle first: taking turns spreads the requests over every
    # connection, so over every worker (the most recent one alone would mostly reach one).
    idle: deque[tuple[asyncio.StreamReader, asyncio.StreamWriter]] = deque()
    opened = [0, 0]  # open now, most at once
    waited = [0]  # requests that found every allowed connection busy

    async def connection() -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        while idle:
            reader, writer = idle.popleft()
            if not reader.at_eof():  # the server closes connections idle past its keep-alive
                return reader, writer
            writer.close()
            opened[0] -= 1
        pair = await asyncio.open_connection(procs.LOOPBACK, port)
        opened[0] += 1
        opened[1] = max(opened[1], opened[0])
        return pair

    async def one(number: int, due: float, start: float, gate: asyncio.Semaphore) -> None:
        loop = asyncio.get_running_loop()
        await asyncio.sleep(max(0.0, start + due - loop.time()))
        scheduled = start + due
        lags.append(loop.time() - scheduled)  # how late the generator itself woke up
        message = _request_bytes(scenario, port, 0, number)
        if gate.locked():
            waited[0] += 1
        async with gate:
            for attempt in (1, 2):  # once more on a fresh connection if a pooled one was gone
                reader, writer = await connection()
                try:
                    writer.write(message)
                    await writer.drain()
                    status, _ = await _read_response(reader)  # an arrival is not retried
                except (OSError, asyncio.IncompleteReadError):
                    writer.close()
                    opened[0] -= 1
                    if attempt == 2:
                        errors[0] += 1
                    continue
                latencies.append(loop.time() - scheduled)
                of_status.setdefault(status, []).append(latencies[-1])
                statuses[status] += 1
                idle.append((reader, writer))
                return

    async def main() -> tuple[float, int]:
        loop = asyncio.get_running_loop()
        gate = asyncio.Semaphore(args.open_connections)
        start = loop.time() + 0.1  # every task is created before the first is due
        tasks = [asyncio.create_task(one(n, due, start, gate)) for n, due in enumerate(schedule)]
        last_due = schedule[-1] if schedule else 0.0
        _, pending = await asyncio.wait(tasks, timeout=last_due + 0.1 + args.open_grace)
        for task in pending:
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)
        for _, writer in idle:
            writer.close()
        return loop.time() - start, len(pending)

    seconds, unanswered = asyncio.run(main())
    p50, p99, worst = _percentiles(latencies)
    return Result(
        scenario.name,
        len(latencies),
        seconds,
        p50,
        p99,
        worst,
        dict(statuses),
        errors[0],
        offered_rps=args.rate,
        scheduled=len(schedule),
        lag_ms=_percentiles(lags),
        connections=opened[1],
        waited=waited[0],
        unanswered=unanswered,
        by_status_ms={status: _percentiles(values) for status, values in of_status.items()},
    )


# --- set-up, scenarios, report -------------------------------------------------------------


def python_scenarios(scenarios: list[Scenario], steps: int, plan_ids: Sequence[str]) -> None:
    """Give the scenarios what the Python client needs (bodies, headers, paths)."""
    rng = random.Random()
    run = os.urandom(4).hex()
    for scenario in scenarios:
        key = scenario.key

        def auth(_: int, __: int, key: str = key) -> dict[str, str]:
            return {} if key == "-" else {"Authorization": f"Bearer {key}"}

        if scenario.method == "POST":
            idempotent = scenario.extra == "idempotent"
            template = plan_template(steps, scenario.trials)

            def body(tid: int, n: int, template: str = template) -> bytes:
                values = (run, tid, n, -25.9 + rng.uniform(-1, 1), -17 + rng.uniform(-1, 1), 2.1)
                return (template % values).encode()

            def post_headers(
                tid: int, n: int, key: str = key, idempotent: bool = idempotent
            ) -> dict[str, str]:
                headers = {"Authorization": f"Bearer {key}", "Content-Type": "application/json"}
                if idempotent:
                    headers["Idempotency-Key"] = f"load-{run}-{tid}-{n}-{rng.getrandbits(32)}"
                return headers

            scenario.body, scenario.headers = body, post_headers
        elif scenario.extra != "-":

            def html_headers(tid: int, n: int, key: str = key) -> dict[str, str]:
                return {"Authorization": f"Bearer {key}", "Accept": "text/html"}

            def schedule_path(tid: int, n: int) -> str:
                return f"/v1/plans/{plan_ids[(n + tid) % len(plan_ids)]}/schedule"

            scenario.headers, scenario.path_for = html_headers, schedule_path
        else:
            scenario.headers = auth


def seed_plans(server: procs.ServiceProcess, key: str, count: int, steps: int) -> list[str]:
    """Store ``count`` plans (for the schedule scenario); returns their ids."""
    ids = []
    for n in range(count):
        body = example_request(patient_ref=f"MRN-load-seed-{n}")
        body["measurements"]["e_x_mm"] = round(-25.9 + n / 100, 3)
        body["correction"] = plan_correction(steps)
        answer = server.request(
            "POST",
            "/v1/plans",
            json.dumps(body).encode(),
            procs.bearer(key, Content_Type="application/json"),
        )
        if answer.status != 201:
            raise RuntimeError(f"seeding a plan: {answer.status} {answer.body[:300]!r}")
        ids.append(str(answer.json()["id"]))
    return ids


def environment(args: argparse.Namespace, database_url: str, client: str) -> None:
    versions = ", ".join(
        f"{name} {metadata.version(name)}"
        for name in ("uvicorn", "fastapi", "pydantic", "sqlalchemy", "numpy", "scipy")
    )
    print(f"python {platform.python_version()}, {versions}")
    print(
        f"cpus {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}, "
        f"database {database_url.split(':', 1)[0]}, uvicorn workers {args.workers}, "
        f"clients {args.clients}, {args.duration} s per scenario (at most "
        f"{args.max_requests} requests), load generator {client}, {args.steps} steps a plan"
    )


def report(results: list[Result]) -> None:
    base = results[0]
    print()
    print(
        f"{'scenario':<38} {'requests':>8} {'req/s':>8} {'plans/s':>8} {'p50 ms':>8} "
        f"{'p99 ms':>8} {'max ms':>8} {'x livez req/s':>13} {'x livez p50':>11} "
        f"{'x livez p99':>11}  server CPU s (per worker); statuses"
    )
    print("  (req/s counts every answer, 503 refusals too; plans/s only the 201s, plans made)")
    closed = [r for r in results if r.offered_rps is None]
    opened = [r for r in results if r.offered_rps is not None]
    for r in closed:
        slower = base.rps / r.rps if r.rps else float("inf")
        p50 = r.p50_ms / base.p50_ms if base.p50_ms else float("nan")
        p99 = r.p99_ms / base.p99_ms if base.p99_ms else float("nan")
        statuses = ", ".join(f"{k}: {v}" for k, v in sorted(r.statuses.items()))
        errors = f", socket errors {r.errors}" if r.errors else ""
        cpu = r.cpu
        if r.bound:
            errors += " (stopped at --max-requests: req/s understated with wrk)"
        print(
            f"{r.name:<38} {r.requests:>8} {r.rps:>8.1f} {_planned_cell(r):>8} "
            f"{r.p50_ms:>8.1f} {r.p99_ms:>8.1f} {r.max_ms:>8.1f} {slower:>13.1f} {p50:>11.1f} "
            f"{p99:>11.1f}  {cpu}; {statuses}{errors}"
        )
    if opened:
        print()
        print(
            f"{'open loop (Poisson arrivals)':<38} {'offered':>8} {'sent':>8} {'answered':>8} "
            f"{'req/s':>8} {'plans/s':>8} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}  generator "
            "lag p50/p99/max ms; connections; server CPU s; statuses"
        )
    for r in opened:
        statuses = ", ".join(f"{k}: {v}" for k, v in sorted(r.statuses.items()))
        if r.errors:
            statuses += f", socket errors {r.errors}"
        if r.waited:
            statuses += f", {r.waited} waited for a connection"
        if r.unanswered:
            statuses += f", unanswered at the end of the wait {r.unanswered}"
        cpu = r.cpu
        lag = "/".join(f"{value:.1f}" for value in r.lag_ms)
        print(
            f"{r.name:<38} {r.offered_rps:>6g}/s {r.scheduled:>8} {r.requests:>8} {r.rps:>8.1f} "
            f"{_planned_cell(r):>8} {r.p50_ms:>8.1f} {r.p99_ms:>8.1f} {r.max_ms:>8.1f}  {lag}; "
            f"{r.connections}; {cpu}; {statuses}"
        )
        for status, (p50, p99, worst) in sorted(r.by_status_ms.items()):
            print(f"  answered {status}: p50 {p50:.1f} ms, p99 {p99:.1f} ms, max {worst:.1f} ms")
    if opened:
        print("  (latency from each request's scheduled time to the end of its answer)")
    # Throughput is judged closed loop, latency open loop below saturation (a closed loop's
    # mean latency is only clients / throughput).
    print()
    for r in results:
        if r.name.startswith("POST /v1/plans (") and r.offered_rps is None:
            met = r.planned_per_s >= TARGET_PLANS_PER_S
            print(
                f"target {r.name} >= {TARGET_PLANS_PER_S:g} plans/s closed loop: "
                f"{'MET' if met else 'NOT MET'} ({r.planned_per_s:.1f} planned plans/s, "
                f"{r.rps:.1f} answers/s)"
            )
        if r.offered_rps is not None:
            # a 503 refusal is answered fast: its latency must not count toward the target,
            # nor its answer as a plan served at the rate offered
            planned_p99 = r.by_status_ms.get("201", (math.nan, math.nan, math.nan))[1]
            met = planned_p99 < TARGET_P99_MS and r.planned == r.scheduled
            print(
                f"target {r.name} p99 < {TARGET_P99_MS:g} ms, every request planned: "
                f"{'MET' if met else 'NOT MET'} (p99 of the 201s {planned_p99:.1f} ms, "
                f"{r.planned} of {r.scheduled} planned, {r.planned_per_s:.1f} planned plans/s "
                f"of {r.offered_rps:g} offered)"
            )


def _planned_cell(r: Result) -> str:
    """The plans/s column of ``r``: its planned plans per second, a dash where it makes none."""
    return f"{r.planned_per_s:.1f}" if r.plans else "-"


# --- profile --------------------------------------------------------------------------------

#: Parts of the POST path, by a frame each sample's stack holds (the first that matches).
BUCKETS: tuple[tuple[str, str], ...] = (
    ("assembly-mode counts (gsfixator_core.kinematics.modes)", "gsfixator_core/kinematics/modes/"),
    ("rest of the core (gsfixator_core)", "gsfixator_core/"),
    ("plan content: service/plans/service.py (outside the core)", "service/plans/service.py"),
    ("audit append (service/audit/service.py)", "service/audit/service.py"),
    ("API key check (service/keys/service.py)", "service/keys/service.py"),
    ("idempotency (service/plans/idempotency.py)", "service/plans/idempotency.py"),
    ("storing: PlanRepository.insert", "service/plans/repository.py"),
    ("plan stamping (store.stamped)", "stamped (service/plans/store.py"),
    ("plan dump (store.plan_text)", "plan_text (service/plans/store.py"),
    ("creation transaction, commit (sqlalchemy, sqlite3)", "service/plans/store.py"),
    ("request body parsing and validation (fastapi, pydantic)", "fastapi/routing.py"),
    ("middleware (service/middleware.py)", "service/middleware.py"),
    ("HTTP: uvicorn, h11, asyncio", ""),
)


def profile(server: procs.ServiceProcess, scenario: Scenario, args: argparse.Namespace) -> None:
    spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(spy).exists():
        print("\n--profile: py-spy is not installed (pip install py-spy); skipped")
        return
    assert server.process is not None
    raw = Path(tempfile.mkdtemp(prefix="gsfx-spy-")) / "post.txt"
    seconds = max(3, min(args.duration, 10))
    print(f"\nprofile: py-spy --gil of the server during {seconds} s of POST /v1/plans")
    spying = subprocess.Popen(
        [
            spy, "record", "--gil", "--nonblocking", "--rate", "100", "--format", "raw",
            "--duration", str(seconds), "--pid", str(server.process.pid), "--output", str(raw),
        ],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    quick = argparse.Namespace(**{**vars(args), "duration": seconds + 1})
    result = run(scenario, server.port, quick, raw.parent, args.steps)
    spying.wait(timeout=60)
    print(
        f"  (during it: {result.planned_per_s:.1f} planned plans/s of {result.rps:.1f} answers/s, "
        f"p50 {result.p50_ms:.0f} ms)"
    )
    samples: Counter[str] = Counter()
    functions: Counter[str] = Counter()
    total = 0
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        n = int(count)
        total += n
        bucket = next(label for label, marker in BUCKETS if marker in stack)
        samples[bucket] += n
        leaf = stack.split(";")[-1]
        functions[re.sub(r":\d+\)$", ")", leaf)] += n
    if not total:
        print("  no samples (is ptrace allowed?)")
        return
    print(f"  {total} samples of the thread holding the GIL; share of the samples by part:")
    for label, _ in BUCKETS:
        print(f"  {100 * samples[label] / total:5.1f}%  {label}")
    print("  hottest functions (own time):")
    for name, n in functions.most_common(12):
        print(f"  {100 * n / total:5.1f}%  {name}")


class Stopwatch:
    """Adds up the time spent in named parts: ``with watch("part"): ...``."""

    def __init__(self) -> None:
        self.times: dict[str, list[float]] = {}
        self._name = ""
        self._started = 0.0

    def __call__(self, name: str) -> Stopwatch:
        self._name = name
        return self

    def __enter__(self) -> None:
        self._started = time.perf_counter()

    def __exit__(self, *_: object) -> None:
        self.times.setdefault(self._name, []).append(time.perf_counter() - self._started)


def breakdown(database_url: str, key: str, steps: int, repeats: int = 40) -> None:
    """The POST path's parts timed one by one in this process, on one thread, without HTTP
    (medians of ``repeats`` calls after 3 warm-ups; each part as the service calls it)."""
    import statistics

    from service.audit import service as audit
    from service.auth.canonical import sha256_hex
    from service.db.engine import WRITE, Database
    from service.keys import service as keys
    from service.plans import service as planning
    from service.plans import store
    from service.plans.repository import PlanRepository
    from service.schemas import PlanRequest
    from service.settings import Settings

    settings = Settings(database_url=database_url, auth="on")
    database = Database.connect(database_url, pool_size=2)
    watch = Stopwatch()
    from gsfixator_core import pipeline as core_schedule

    counts_part = "  of which: assembly-mode counts (gsfixator_core.assembly_mode_counts)"
    original_counts = core_schedule.assembly_mode_counts

    def counted(*arguments: Any) -> Any:
        started = time.perf_counter()
        try:
            return original_counts(*arguments)
        finally:
            watch.times.setdefault(counts_part, []).append(time.perf_counter() - started)

    core_schedule.assembly_mode_counts = counted  # type: ignore[attr-defined]
    try:
        with database.sessions() as session:
            for n in range(repeats + 3):
                body = example_request(patient_ref=f"MRN-breakdown-{n}")
                body["measurements"]["e_x_mm"] = round(-25.9 + n / 50, 3)
                body["correction"] = plan_correction(steps)
                raw = json.dumps(body).encode()
                with watch("API key check (keys.authenticate_in)"):
                    keys.authenticate_in(database, key)
                with watch("request validation (PlanRequest)"):
                    request = PlanRequest.model_validate_json(raw)
                with watch("plan computation (service.plans.service and the core)"):
                    content = planning.checked_plan_content(
                        planning.plan_content, request, settings
                    )
                with watch("plan stamping and dump (store.stamped, store.plan_text)"):
                    plan = store.stamped(content, None)
                    text = store.plan_text(plan)
                with watch("storing: plan insert + audit append + commit"), session.begin():
                    session.connection(execution_options=WRITE)
                    PlanRepository(session).insert(
                        store.plan_columns(plan),
                        plan_json=text,
                        request_json=raw.decode(),
                        created_by=None,
                    )
                    audit.append(
                        session,
                        audit.Origin.of_command({"bench": n}),
                        action="plan.create",
                        status=201,
                        plan_id=plan.id,
                        document_sha256=sha256_hex(text),
                    )
    finally:
        core_schedule.assembly_mode_counts = original_counts  # type: ignore[attr-defined]
        database.dispose()
    print(f"\nbreakdown of POST /v1/plans in this process, one thread, no HTTP ({steps} steps;")
    print(f"medians of {repeats} calls):")
    total = 0.0
    order = sorted(watch.times, key=lambda name: name == counts_part)  # the part after the whole
    order.insert(
        order.index("plan computation (service.plans.service and the core)") + 1, order.pop()
    )
    for name in order:
        median = statistics.median(watch.times[name][3:]) * 1e3
        total += 0.0 if name.startswith(" ") else median
        print(f"  {median:7.2f} ms  {name}")
    print(f"  {total:7.2f} ms  sum (the HTTP layer, middleware and thread hops come on top)")


def run(
    scenario: Scenario, port: int, args: argparse.Namespace, directory: Path, steps: int
) -> Result:
    if scenario.open_loop:
        return run_open(scenario, port, args)
    if args.client == "wrk":
        return run_wrk(scenario, port, args, directory, steps)
    return run_python(scenario, port, args)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--duration", type=int, default=10, help="seconds per scenario (10)")
    parser.add_argument("--clients", type=int, default=16, help="concurrent connections (16)")
    parser.add_argument(
        "--max-requests",
        type=int,
        default=200_000,
        help="most requests per scenario, a safety bound (200000); a scenario that reaches it "
        "is marked: wrk then still divides by the whole duration",
    )
    parser.add_argument("--workers", type=int, default=2, help="uvicorn worker processes (2)")
    parser.add_argument("--steps", type=int, default=10, help="correction steps a plan (10)")
    parser.add_argument(
        "--uncertainty-trials",
        type=int,
        default=1000,
        help="Monte Carlo trials of each plan's uncertainty (1000, the service's default; 0: off)",
    )
    parser.add_argument("--database-url", default="", help="default: a fresh SQLite file")
    parser.add_argument("--client", choices=("auto", "wrk", "python"), default="auto")
    parser.add_argument(
        "--scenarios",
        default="plans,plans-certain,idempotent,schedule,open",
        help="besides livez (always first): any of plans, plans-certain (the uncertainty "
        "off), idempotent, schedule, open",
    )
    parser.add_argument(
        "--rate", type=float, default=100.0, help="open loop: plans offered per second (100)"
    )
    parser.add_argument(
        "--open-connections",
        type=int,
        default=64,
        help="open loop: most connections open at once (64); past it a request waits, "
        "and the wait counts in its latency",
    )
    parser.add_argument(
        "--open-grace",
        type=float,
        default=10.0,
        help="open loop: seconds to wait for answers after the last request was due (10)",
    )
    parser.add_argument(
        "--seed", type=int, default=1, help="open loop: seed of the arrival times (1)"
    )
    parser.add_argument("--profile", action="store_true", help="py-spy of POST /v1/plans")
    args = parser.parse_args(argv)
    global UNCERTAINTY_TRIALS
    UNCERTAINTY_TRIALS = args.uncertainty_trials
    if not 1 <= args.duration <= 120 or not 1 <= args.clients <= 256:
        parser.error("--duration must be 1-120 s and --clients 1-256")
    if not 0 < args.rate <= 2000 or not 1 <= args.open_connections <= 1024:
        parser.error("--rate must be in (0, 2000] and --open-connections 1-1024")
    if not 0 <= args.open_grace <= 60:
        parser.error("--open-grace must be 0-60 s")
    wanted = [name.strip() for name in args.scenarios.split(",") if name.strip()]
    if not set(wanted) <= {"plans", "plans-certain", "idempotent", "schedule", "open"}:
        parser.error("--scenarios takes plans, plans-certain, idempotent, schedule, open")
    if args.profile and "plans" not in wanted:
        wanted.insert(0, "plans")
    if args.client == "auto":
        args.client = "wrk" if shutil.which("wrk") else "python"
    if args.client == "wrk" and not shutil.which("wrk"):
        parser.error("wrk is not installed (apt-get install wrk), use --client python")

    directory = Path(tempfile.mkdtemp(prefix="gsfx-load-"))  # scripts, server log, SQLite file
    try:
        return measure(args, wanted, directory)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def measure(args: argparse.Namespace, wanted: list[str], directory: Path) -> int:
    """Set up, run every scenario, report; the exit status (1 if the audit chain fails)."""
    url = args.database_url or f"sqlite+pysqlite:///{directory / 'load.sqlite3'}"
    environment(args, url, args.client)
    procs.migrate(url, cwd=directory)
    integration = procs.create_key(url, "integration", cwd=directory, name="bench/load.py")
    clinician = procs.create_key(url, "clinician", cwd=directory, name="bench/load.py reader")
    server = procs.ServiceProcess(
        url,
        log_path=directory / "server.log",
        workers=args.workers,
        GSFIXATOR_LOG_LEVEL="warning",
        GSFIXATOR_PLANS_PER_MINUTE="1000000",  # measures throughput, not the per-key limit
    )
    with server:
        plan_ids = seed_plans(server, integration, 20, args.steps)
        available = {
            "plans": Scenario(
                f"POST /v1/plans ({args.uncertainty_trials} trials)",
                "POST",
                "/v1/plans",
                integration,
            ),
            "plans-certain": Scenario(
                "POST /v1/plans (uncertainty off)", "POST", "/v1/plans", integration, trials=0
            ),
            "idempotent": Scenario(
                "POST /v1/plans + Idempotency-Key", "POST", "/v1/plans", integration, "idempotent"
            ),
            "schedule": Scenario(
                "GET /v1/plans/{id}/schedule text/html",
                "GET",
                f"/v1/plans/{plan_ids[0]}/schedule",
                clinician,
                ",".join(plan_ids),
            ),
            "open": Scenario(
                f"POST /v1/plans at {args.rate:g}/s",
                "POST",
                "/v1/plans",
                integration,
                open_loop=True,
            ),
        }
        scenarios = [Scenario("GET /livez", "GET", "/livez", "-")]
        scenarios += [available[name] for name in wanted]
        # The asyncio client serves the open loop whatever --client says.
        in_python = [s for s in scenarios if args.client == "python" or s.open_loop]
        python_scenarios(in_python, args.steps, plan_ids)
        warm = argparse.Namespace(**{**vars(args), "duration": 1, "max_requests": 50})
        results = []
        workers = server.worker_pids()
        for scenario in scenarios:
            run(scenario, server.port, warm, directory, args.steps)  # warm-up, not counted
            before = [procs.cpu_seconds(pid) for pid in workers]
            results.append(run(scenario, server.port, args, directory, args.steps))
            results[-1].bound = results[-1].requests >= args.max_requests
            results[-1].worker_cpu_s = [
                procs.cpu_seconds(pid) - cpu for pid, cpu in zip(workers, before, strict=True)
            ]
            print(f"  {scenario.name}: {results[-1].rps:.1f} req/s", flush=True)
        report(results)
        if args.profile:
            profile(server, available["plans"], args)
    if args.profile:
        breakdown(url, integration, args.steps)
    verified = procs.audit_verify(url, cwd=directory)
    print(f"\n{(verified.stdout or verified.stderr).strip()}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0 if verified.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
