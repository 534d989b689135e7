"""CPU of one plan, stage by stage, and the direct kinematics against fsolve at 1, 30, 1000 poses.

Run from the repository root (by hand; it is not part of the test suite):

    PYTHONPATH=. .venv/bin/python bench/stages.py                 # both parts
    PYTHONPATH=. .venv/bin/python bench/stages.py --repeats 20    # fewer plans per request
    PYTHONPATH=. .venv/bin/python bench/stages.py --part forward  # only the kinematics

Part 1, ``plan``: for the README's right tibia (``examples/plan-right-tibia.json``, the fewest
days searched) and the paper's Example 1 (10 steps, ``rate_limit`` and ``bone_contact``
overridden, the load benchmark's body), each with 0 and 1000 Monte Carlo trials, the CPU
(``time.process_time``, one thread, no HTTP) of every stage the service runs for
``POST /v1/plans``, in the order it runs them:

- the API key check (``service.keys.service.authenticate_in``, as the credentials middleware
  calls it: on a connection of its own), the body's parse and validation
  (``PlanRequest.model_validate_json``);
- the core, split into the functions ``gsfixator_core.pipeline.plan_correction`` calls (each
  timed exclusive of the others it calls back, e.g. ``realisable``'s candidates); "rest of the
  core" is what ``plan_correction`` spends outside them;
- the service's own conversion of the core result (``schedule_content``), the stamping and
  the JSON text of the stored document, the plan row's insert, the audit append, the commit;
- the rendering of the patient's printable page (``render_html``) and of the PDF, which a
  ``POST`` does not do (a later ``GET`` does): shown apart, not summed;
- the whole ``POST /v1/plans`` through the ASGI app (Starlette's TestClient, SQLite, keys on):
  its difference from the stages' sum is the framework, middleware and thread hops.

Medians (and minima) over ``--repeats`` plans after 3 warm-ups, every body different.

Part 2, ``forward``: ``forward.solve_pose`` (one pose per call, in a loop) and
``forward.solve_poses`` (the batch in one call) at 1, 30 and 1000 random poses of Example 3's
frame, against ``scipy.optimize.fsolve`` with finite differences and with the analytic Jacobian
on the same poses and guesses in the same run (bench/kinematics.py's baseline), per pose.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TIBIA_FILE = ROOT / "examples" / "plan-right-tibia.json"

#: The functions of ``gsfixator_core.pipeline`` timed as stages (those present are wrapped).
CORE_STAGES = (
    "validate_options",
    "mounting_solution",
    "check_reachable",
    "check_conditioning",
    "start_pose",
    "measurement_warnings",
    "points_of_interest",
    "candidate",
    "fewest_days",
    "rate_refusal",
    "rate_override_warning",
    "realisable",
    "path_report",
    "path_verdicts",
    "distance_from_segment_mm",
    "condition_warnings",
    "assembly_mode_counts",
    "correction_uncertainty",
)
CORE_TOTAL = "core: plan_correction (total)"
CORE_REST = "core: rest of plan_correction"
POST = "POST /v1/plans through the app (TestClient)"


class Clock:
    """CPU seconds of named stages, each exclusive of the timed stages it calls."""

    def __init__(self) -> None:
        self.times: dict[str, list[float]] = {}
        self._stack: list[list[float]] = []  # [start, time of timed children]
        self._current: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        frame = [time.process_time(), 0.0]
        self._stack.append(frame)
        try:
            yield
        finally:
            elapsed = time.process_time() - frame[0]
            self._stack.pop()
            if self._stack:
                self._stack[-1][1] += elapsed
            self._current[name] = self._current.get(name, 0.0) + elapsed - frame[1]

    def inclusive(self, name: str, seconds: float) -> None:
        """Record a stage measured by the caller (not part of the exclusive bookkeeping)."""
        self._current[name] = self._current.get(name, 0.0) + seconds

    def next_run(self) -> None:
        """Close one plan's figures (a stage not run in it counts 0)."""
        for name in [*self.times, *(n for n in self._current if n not in self.times)]:
            self.times.setdefault(name, []).append(self._current.get(name, 0.0))
        self._current = {}


def _wrap_core(clock: Clock) -> Callable[[], None]:
    """Time the stages of ``plan_correction`` where it calls them; returns the undo."""
    from gsfixator_core import pipeline as schedule

    originals: dict[str, Any] = {}
    for name in CORE_STAGES:
        fn = getattr(schedule, name, None)
        if not callable(fn):
            continue
        originals[name] = fn

        def timed(*args: Any, _fn: Any = fn, _name: str = name, **kwargs: Any) -> Any:
            with clock(f"core: {_name}"):
                return _fn(*args, **kwargs)

        setattr(schedule, name, timed)

    def undo() -> None:
        for name, fn in originals.items():
            setattr(schedule, name, fn)

    return undo


def requests() -> dict[str, dict[str, Any]]:
    """The benchmark's requests by name: the README tibia and the paper's Example 1."""
    from bench.load import plan_correction
    from tests.service.fakes import example_request

    tibia = json.loads(TIBIA_FILE.read_text())
    example1 = example_request(patient_ref="MRN-stages")
    out: dict[str, dict[str, Any]] = {}
    for trials in (0, 1000):
        t = copy.deepcopy(tibia)
        t["correction"]["uncertainty_trials"] = trials
        out[f"README tibia, {trials} trials"] = t
        e = copy.deepcopy(example1)
        e["correction"] = plan_correction(10, trials)
        out[f"Example 1, 10 steps, {trials} trials"] = e
    return out


def _varied(body: dict[str, Any], n: int) -> bytes:
    """``body`` for plan ``n``: another patient and a 0.01 mm different proximal height, so no
    two bodies are the same (and the plans stay the same case)."""
    b = copy.deepcopy(body)
    b["patient_ref"] = f"MRN-stages-{n}"
    b["measurements"]["b_mm"] = round(b["measurements"]["b_mm"] + (n % 7) * 0.01, 3)
    return json.dumps(b).encode()


def bench_plans(args: argparse.Namespace, directory: Path) -> None:
    """Part 1: the stages of each request (module docstring)."""
    from fastapi.testclient import TestClient

    from service.app import create_app
    from service.audit import service as audit
    from service.auth.canonical import sha256_hex
    from service.db.engine import WRITE, Database
    from service.keys import service as keys
    from service.plans import core_inputs, store
    from service.plans import service as planning
    from service.plans.repository import PlanRepository
    from service.render.html import render_html
    from service.render.pdf import render_pdf
    from service.schemas import PlanRequest
    from service.settings import Settings
    from tests.service import procs

    url = f"sqlite+pysqlite:///{directory / 'stages.sqlite3'}"
    procs.migrate(url, cwd=directory)
    key = procs.create_key(url, "integration", cwd=directory, name="bench/stages.py")
    settings = Settings(database_url=url, auth="on")
    database = Database.connect(url, pool_size=2)
    os.environ.update(DATABASE_URL=url, GSFIXATOR_AUTH="on", GSFIXATOR_LOG_LEVEL="warning")
    app = create_app(Settings(database_url=url, auth="on", log_level="warning"))
    summary: list[tuple[str, float, float, float]] = []
    try:
        with database.sessions() as session, TestClient(app) as client:
            for label, body in requests().items():
                clock = Clock()
                undo = _wrap_core(clock)
                try:
                    for n in range(args.repeats + 3):
                        raw = _varied(body, n)
                        with clock("API key check (keys.authenticate_in)"):
                            keys.authenticate_in(database, key)
                        with clock("body parse + validation (PlanRequest)"):
                            request = PlanRequest.model_validate_json(raw)
                        started = time.process_time()
                        with clock(CORE_REST):
                            frame = planning.core_frame(request.frame)
                            measurements, used = core_inputs.plan_measurements(request)
                            options = core_inputs.core_options(request, settings, None)
                            planning.check_limits(request, settings, None)
                            result = planning.plan_correction(frame, measurements, options)
                        clock.inclusive(CORE_TOTAL, time.process_time() - started)
                        with clock("service: schedule_content (core result -> PlanContent)"):
                            content = planning.schedule_content(request, frame, result, used)
                        with clock("service: stamping + JSON text (store.stamped, plan_text)"):
                            plan = store.stamped(content, None)
                            text = store.plan_text(plan)
                        session.begin()
                        with clock("storage: plan row insert"):
                            session.connection(execution_options=WRITE)
                            PlanRepository(session).insert(
                                store.plan_columns(plan),
                                plan_json=text,
                                request_json=raw.decode(),
                                created_by=None,
                            )
                        with clock("storage: audit append"):
                            audit.append(
                                session,
                                audit.Origin.of_command({"bench": n}),
                                action="plan.create",
                                status=201,
                                plan_id=plan.id,
                                document_sha256=sha256_hex(text),
                            )
                        with clock("storage: commit"):
                            session.commit()
                        with clock("(GET) render: schedule page, HTML"):
                            render_html(plan)
                        with clock("(GET) render: schedule, PDF"):
                            render_pdf(plan)
                        clock.next_run()
                finally:
                    undo()
                # The whole POST, with the core unwrapped (its stages would be counted again,
                # and process_time counts the app's threads too).
                posts = []
                for n in range(args.repeats + 3):
                    started = time.process_time()
                    answer = client.post(
                        "/v1/plans",
                        content=_varied(body, 10_000 + n),
                        headers={
                            "Authorization": f"Bearer {key}",
                            "Content-Type": "application/json",
                        },
                    )
                    posts.append(time.process_time() - started)
                    if answer.status_code != 201:
                        raise SystemExit(f"{label}: {answer.status_code} {answer.text[:300]}")
                clock.times[POST] = posts
                summary.append(print_stages(label, clock, args.repeats))
    finally:
        database.dispose()
    print("\nsummary, CPU ms a plan (median):")
    print("| request | core | all stages of a POST | POST through the app |")
    print("| --- | --- | --- | --- |")
    for label, core, stages, post in summary:
        print(f"| {label} | {core:.2f} | {stages:.2f} | {post:.2f} |")


def print_stages(label: str, clock: Clock, repeats: int) -> tuple[str, float, float, float]:
    """Print one request's stages; returns (label, core, sum of stages, whole POST) in ms."""

    def med(name: str) -> float:
        return statistics.median(clock.times[name][3:]) * 1e3

    def low(name: str) -> float:
        return min(clock.times[name][3:]) * 1e3

    print(f"\n{label}: CPU ms a plan, median (min) of {repeats}")
    summed = 0.0
    for name in clock.times:
        if name in (CORE_TOTAL, POST) or name.startswith("(GET)"):
            continue
        if name.startswith("core: ") and max(clock.times[name]) == 0.0:
            continue
        summed += med(name)
        print(f"  {med(name):8.3f} ({low(name):7.3f})  {name}")
    print(f"  {med(CORE_TOTAL):8.3f} ({low(CORE_TOTAL):7.3f})  = {CORE_TOTAL}")
    print(f"  {summed:8.3f}            = sum of the stages above (medians)")
    post = med(POST)
    print(f"  {post:8.3f} ({low(POST):7.3f})  {POST}")
    print(f"  {post - summed:8.3f}            = the app around the stages (framework, middleware)")
    for name in clock.times:
        if name.startswith("(GET)"):
            print(f"  {med(name):8.3f} ({low(name):7.3f})  {name}")
    return label, med(CORE_TOTAL), summed, post


def bench_forward(args: argparse.Namespace) -> None:
    """Part 2: direct kinematics per pose at 1, 30 and 1000 poses against fsolve."""
    from bench.kinematics import FsolveBaseline, random_poses
    from gsfixator_core import Frame, solve_pose, solve_poses

    frame = Frame.from_triangles([100.0] * 3, [100.0] * 3)
    rng = np.random.default_rng(args.seed)
    p_true, r_true, p_guess, r_guess = random_poses(rng, 1000)
    lengths = frame.strut_lengths_mm(p_true, r_true)
    fd, an = FsolveBaseline(frame, False), FsolveBaseline(frame, True)
    print("\ndirect kinematics, us a pose: median (min) of the repeats; the same poses and")
    print("guesses for every solver; worst joint error of ours against the true poses")
    print(
        "| poses | solve_pose (loop) | solve_poses (batch) | fsolve finite-diff | "
        "fsolve analytic | fsolve / solve_pose | worst error mm |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for n in (1, 30, 1000):
        sl = slice(0, n)
        repeats = max(5, min(2000, 3000 // n))
        base_repeats = max(3, min(200, 300 // n))

        def loop(sl: slice = sl) -> None:
            for i in range(sl.start, sl.stop):
                solve_pose(frame, lengths[i], p_guess[i], r_guess[i])

        def batch(sl: slice = sl) -> None:
            solve_poses(frame, lengths[sl], p_guess[sl], r_guess[sl])

        def fsolve_with(solver: FsolveBaseline, sl: slice = sl) -> Callable[[], None]:
            def run() -> None:
                for i in range(sl.start, sl.stop):
                    solver.solve(lengths[i], p_guess[i], r_guess[i])

            return run

        rows = [
            timed_per_pose(loop, repeats, n),
            timed_per_pose(batch, repeats, n),
            timed_per_pose(fsolve_with(fd), base_repeats, n),
            timed_per_pose(fsolve_with(an), base_repeats, n),
        ]
        poses = solve_poses(frame, lengths[sl], p_guess[sl], r_guess[sl])
        joints = frame.distal_joints_world_mm(poses.position_mm, poses.rotation)
        truth = frame.distal_joints_world_mm(p_true[sl], r_true[sl])
        error = float(np.abs(joints - truth).max())
        cells = " | ".join(f"{m:.2f} ({lo:.2f})" for m, lo in rows)
        print(f"| {n} | {cells} | {rows[2][0] / rows[0][0]:.0f} x | {error:.1e} |")


def timed_per_pose(fn: Callable[[], None], repeats: int, n: int) -> tuple[float, float]:
    """Median and minimum microseconds a pose of ``fn`` (which solves ``n``) over ``repeats``,
    after two warm-up calls; CPU time of this process."""
    fn()
    fn()
    times = []
    for _ in range(repeats):
        started = time.process_time()
        fn()
        times.append((time.process_time() - started) / n * 1e6)
    return statistics.median(times), min(times)


def environment() -> None:
    versions = ", ".join(
        f"{name} {metadata.version(name)}"
        for name in ("numpy", "scipy", "numba", "fastapi", "pydantic", "sqlalchemy")
        if _installed(name)
    )
    print(f"Python {platform.python_version()}, {versions}; {os.cpu_count()} CPUs")
    print(f"load average at the start {os.getloadavg()[0]:.2f}")


def _installed(name: str) -> bool:
    try:
        metadata.version(name)
    except metadata.PackageNotFoundError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=40, help="timed plans per request (40)")
    parser.add_argument("--part", choices=("all", "plan", "forward"), default="all")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args(argv)
    environment()
    if args.part in ("all", "plan"):
        with tempfile.TemporaryDirectory(prefix="gsfx-stages-") as directory:
            bench_plans(args, Path(directory))
    if args.part in ("all", "forward"):
        bench_forward(args)
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
