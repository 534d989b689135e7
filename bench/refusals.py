"""What a refused request costs: a 1 MB JSON body without a key against a tiny one, and how
long ``/livez`` waits meanwhile, on a real uvicorn with keys required.

Run from the repository root (by hand; it is not part of the test suite):

    PYTHONPATH=. .venv/bin/python bench/refusals.py            # 20 rounds
    PYTHONPATH=. .venv/bin/python bench/refusals.py --rounds 50

It migrates a fresh SQLite file in a temporary directory, starts ``gsfixator serve`` with
keys required on a free 127.0.0.1 port, and for each round sends ``POST /v1/plans`` without a
key with a tiny body and with a body of 55,000 keys (just under 1 MiB, the size limit), each
on a new connection, while a second thread polls ``GET /livez``. It prints the median and
p90 of each answer time and of ``/livez`` while the large bodies are refused.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import threading
import time
from pathlib import Path

from tests.service import procs


def _timed(port: int, body: bytes) -> tuple[float, int]:
    started = time.perf_counter()
    answer = procs.request(
        port, "POST", "/v1/plans", body, {"Content-Type": "application/json"}, timeout=30
    )
    return (time.perf_counter() - started) * 1000, answer.status


def _figures(name: str, values: list[float]) -> str:
    values = sorted(values)
    p90 = values[min(len(values) - 1, int(0.9 * len(values)))]
    return f"{name:<34} median {statistics.median(values):7.1f} ms   p90 {p90:7.1f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=20)
    args = parser.parse_args()
    big = json.dumps({f"k{i}": i for i in range(55_000)}).encode()
    tiny = b'{"a": 1}'
    with tempfile.TemporaryDirectory() as directory:
        workdir = Path(directory)
        database_url = f"sqlite+pysqlite:///{workdir / 'bench.sqlite3'}"
        procs.migrate(database_url, cwd=workdir)
        server = procs.ServiceProcess(database_url, log_path=workdir / "server.log").start()
        try:
            port = server.port
            tiny_ms, big_ms, livez_ms = [], [], []
            for _ in range(3):  # warm up
                _timed(port, tiny)
                _timed(port, big)
            done = threading.Event()

            def poll() -> None:
                while not done.is_set():
                    started = time.perf_counter()
                    procs.request(port, "GET", "/livez", timeout=30)
                    livez_ms.append((time.perf_counter() - started) * 1000)
                    time.sleep(0.005)

            poller = threading.Thread(target=poll, daemon=True)
            for _ in range(args.rounds):
                ms, status = _timed(port, tiny)
                assert status == 401, status
                tiny_ms.append(ms)
            poller.start()
            for _ in range(args.rounds):
                ms, status = _timed(port, big)
                assert status == 401, status
                big_ms.append(ms)
            done.set()
            poller.join()
        finally:
            server.stop()
    print(f"body sizes: tiny {len(tiny)} B, large {len(big)} B; {args.rounds} rounds")
    print(_figures("401, tiny body, no key", tiny_ms))
    print(_figures("401, 1 MB body, no key", big_ms))
    print(_figures("/livez during the 1 MB refusals", livez_ms))


if __name__ == "__main__":
    main()
