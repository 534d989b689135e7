"""Direct-kinematics and whole-plan benchmark of gsfixator_core against baselines.

Run from the repository root:

    PYTHONPATH=. .venv/bin/python bench/kinematics.py            # full table (~1 min)
    PYTHONPATH=. .venv/bin/python bench/kinematics.py --quick    # smaller, for a smoke run
    PYTHONPATH=. .venv/bin/python bench/kinematics.py --profile  # + cProfile of our solver

Every solver gets the same strut lengths and the same starting guesses. basic-robotics
(`pip install basic-robotics`) is optional: its rows are skipped when it is not installed.
See bench/README.md for what each figure means.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import importlib.metadata
import io
import math
import os
import platform
import pstats
import statistics
import sys
import time
import timeit
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import scipy
from scipy.optimize import fsolve
from scipy.spatial.transform import Rotation

from gsfixator_core import (
    CorrectionOptions,
    FixatorError,
    Frame,
    condition_number,
    exp_so3,
    jacobian,
    plan_correction,
    rot_matrix,
    solve_pose,
    solve_poses,
)
from gsfixator_core.kinematics.forward import TOLERANCE_MM
from tests.core import paper

#: The targets: a 100-step plan, the speed-up over fsolve, the pose error.
TARGET_PLAN_MS = 2.0
TARGET_SPEEDUP = 20.0
TARGET_ERROR_MM = 1e-9

#: fsolve's xtol (relative change between iterates). The default 1.49e-8 leaves ~1e-7 mm
#: errors and 1e-10 leaves |dL| ~3e-10 mm; 1e-11 is the loosest decade at which all 1000
#: poses meet our own stop (|dL| < 1e-10 mm) and the 1e-9 mm target. Tighter costs about
#: the same time (one more iteration at most); 1e-14 makes fsolve report "xtol too small".
FSOLVE_XTOL = 1e-11

#: basic-robotics' Newton stops when sum_k |l_k^2 - L_k^2| < tol_f (mm^2 here). 3e-8 mm^2
#: is |dL| < 1e-10 mm for struts of 150 mm and longer: our tolerance. tol_a (stop when the
#: signed sum of the step is small) is switched off so it cannot stop early.
BR_TOL_F_MM2 = 2 * 150.0 * TOLERANCE_MM
BR_MAX_ITERATIONS = 100

OURS_SINGLE = "ours solve_pose (one pose per call)"
OURS_BATCH = "ours solve_poses (whole batch in one call)"


def plan_options(steps: int, *, count_modes: bool = False) -> CorrectionOptions:
    """The paper's strategy (``steps`` equal strut steps, no rate limit in reach), without
    strut catalogue; the targeted figure leaves the assembly-mode counts out (``count_modes``),
    which are not kinematics but a diagnostic of every step."""
    return replace(paper.options(steps), count_assembly_modes=count_modes)


# ----------------------------------------------------------------------------- inputs


def random_poses(
    rng: np.random.Generator, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """True poses and starting guesses around Example 3's workspace.

    Heights 170-230 mm, in-plane offsets up to 30 mm (uniform on the disc), tilt of the ring
    normal up to 20 deg, rotation about z 30-70 deg (Example 3 goes from 60 to 42 deg).
    Guesses: position off by up to 3 mm per axis, rotation by up to 3 deg about a random axis.
    """
    r = 30.0 * np.sqrt(rng.uniform(size=n))
    phi = rng.uniform(0, 2 * np.pi, n)
    p = np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(170.0, 230.0, n)], axis=-1)
    rot = np.empty((n, 3, 3))
    for i in range(n):
        while True:
            g, e = np.radians(rng.uniform(-20.0, 20.0, 2))
            rot[i] = rot_matrix(g, e, np.radians(rng.uniform(30.0, 70.0)))
            if rot[i, 2, 2] >= np.cos(np.radians(20.0)):  # tilt of e_w from z
                break
    dp = rng.uniform(-3.0, 3.0, (n, 3))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    dw = axis * np.radians(rng.uniform(0.0, 3.0, n))[:, None]
    rot_guess = Rotation.from_rotvec(dw).as_matrix() @ rot
    return p, rot, p + dp, rot_guess


# ----------------------------------------------------------------------------- fsolve baseline


def _rodrigues(w: np.ndarray) -> np.ndarray:
    t2 = float(w @ w)
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if t2 < 1e-16:
        return np.eye(3) + k + 0.5 * (k @ k)
    t = math.sqrt(t2)
    return np.eye(3) + (math.sin(t) / t) * k + ((1.0 - math.cos(t)) / t2) * (k @ k)


def _left_jacobian(w: np.ndarray) -> np.ndarray:
    """d exp(w) = [J_l(w) dw]x exp(w)."""
    t2 = float(w @ w)
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if t2 < 1e-16:
        return np.eye(3) + 0.5 * k + (k @ k) / 6.0
    t = math.sqrt(t2)
    return np.eye(3) + ((1.0 - math.cos(t)) / t2) * k + ((t - math.sin(t)) / (t2 * t)) * (k @ k)


class FsolveBaseline:
    """scipy.optimize.fsolve (MINPACK hybrd/hybrj) on the six equations |p + R b_k - a_k| = L_k,
    unknowns x = (p, w) with R = exp(w) R_guess (rotation vector relative to the guess)."""

    def __init__(self, frame: Frame, analytic_jacobian: bool, xtol: float = FSOLVE_XTOL) -> None:
        self.a = np.ascontiguousarray(frame.strut_proximal_mm)
        self.b_t = np.ascontiguousarray(frame.strut_distal_mm.T)
        self.analytic = analytic_jacobian
        self.xtol = xtol

    def _residual(self, x: np.ndarray, r0: np.ndarray, target: np.ndarray) -> np.ndarray:
        arm = (_rodrigues(x[3:]) @ r0 @ self.b_t).T
        v = x[:3] + arm - self.a
        out: np.ndarray = np.sqrt(np.einsum("ij,ij->i", v, v)) - target
        return out

    def _jacobian(self, x: np.ndarray, r0: np.ndarray, target: np.ndarray) -> np.ndarray:
        arm = (_rodrigues(x[3:]) @ r0 @ self.b_t).T
        v = x[:3] + arm - self.a
        n = v / np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
        j = np.empty((6, 6))
        j[:, :3] = n
        j[:, 3:] = np.cross(arm, n) @ _left_jacobian(x[3:])
        return j

    def solve(
        self, lengths: np.ndarray, p0: np.ndarray, r0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        x0 = np.concatenate([p0, np.zeros(3)])
        x, _info, ier, _msg = fsolve(
            self._residual,
            x0,
            args=(r0, lengths),
            fprime=self._jacobian if self.analytic else None,
            xtol=self.xtol,
            full_output=True,
        )
        # ier 2-4 ("xtol too small", "not making progress") still often sit at the root; the
        # residual check in evaluate() is what counts.
        return x[:3], _rodrigues(x[3:]) @ r0, ier == 1


# ----------------------------------------------------------------------------- basic-robotics


class BasicRobotics:
    """basic-robotics 1.x (PyPI basic-robotics, github 64-B1T/basic_robotics) Stewart platform.

    ``api``: the public ``SP.FK(L, protect=True)`` after ``SP.IK(guess)`` has set the starting
    pose (FK starts from the current pose). ``kernel``: its numba Newton-Raphson
    ``faser_high_performance.SPFKinSpaceR`` called directly (what FK runs inside). Poses are
    [x, y, z, rotation vector] relative to the bottom plate at the origin.
    """

    def __init__(self, frame: Frame, tol_f: float, tol_a: float, max_iterations: int) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from basic_robotics.general import faser_high_performance as fhp
            from basic_robotics.general import tm
            from basic_robotics.kinematics import SP
        self.tm = tm
        self.kernel_fn = fhp.SPFKinSpaceR
        self.sp = SP(
            np.ascontiguousarray(frame.strut_proximal_mm.T),
            np.ascontiguousarray(frame.strut_distal_mm.T),
            tm(),
            tm([0.0, 0.0, 200.0, 0.0, 0.0, 0.0]),
            100.0,
            400.0,
            0.0,
            0.0,
            "gsfixator-bench",
        )
        self.sp._tol_f = tol_f
        self.sp._tol_a = tol_a
        self.sp._max_iterations = max_iterations
        self.tol_f, self.tol_a, self.max_iterations = tol_f, tol_a, max_iterations
        self.bj = np.ascontiguousarray(self.sp._bottom_joints_init)
        self.tj = np.ascontiguousarray(self.sp._top_joints_init)

    @staticmethod
    def taa(p: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.concatenate([p, Rotation.from_matrix(r).as_rotvec()])

    def set_guess(self, x0: np.ndarray) -> None:
        self.sp.IK(top_plate_pos=self.tm(x0), protect=True)

    def api(self, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        top, _valid = self.sp.FK(lengths.copy(), protect=True)
        m = top.gTM()
        return m[:3, 3].copy(), m[:3, :3].copy()

    def kernel(self, lengths: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, int]:
        x, it = self.kernel_fn(
            lengths, x0.copy(), self.bj, self.tj, self.max_iterations, self.tol_f, self.tol_a, 0.0
        )
        return x, int(it)


def load_basic_robotics(frame: Frame) -> tuple[BasicRobotics | None, BasicRobotics | None, str]:
    try:
        version = importlib.metadata.version("basic-robotics")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import numba

            # Its IK kernel is @jit(parallel=True): with numba's default 2 OpenMP threads on
            # this shared 2-core box single calls stalled for up to 0.25 s; one thread avoids
            # timing the scheduler instead of the solver.
            numba.set_num_threads(1)
            tight = BasicRobotics(frame, BR_TOL_F_MM2, 0.0, BR_MAX_ITERATIONS)
            default = BasicRobotics(frame, 1e-5 / 2, 1e-5 / 2, 10_000)
        return tight, default, version
    except Exception as exc:  # noqa: BLE001 - any import/compile failure means "skip"
        return None, None, f"unavailable ({type(exc).__name__}: {exc})"


# ----------------------------------------------------------------------------- measurement


@dataclass
class Row:
    name: str
    per_solve_us: list[float] = field(default_factory=list)  # one entry per repeat
    error_mm: np.ndarray | None = None
    residual_mm: np.ndarray | None = None
    note: str = ""


def _timed(fn: Callable[[], float | None]) -> float:
    """Run fn with gc off; fn returns its own time in s (per-call timing) or None."""
    gc.collect()
    gc.disable()
    try:
        t0 = time.perf_counter()
        own = fn()
        t1 = time.perf_counter()
    finally:
        gc.enable()
    return (t1 - t0) if own is None else own


def evaluate(
    frame: Frame,
    p_est: np.ndarray,
    r_est: np.ndarray,
    p_true: np.ndarray,
    r_true: np.ndarray,
    lengths: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Worst distal-joint displacement vs the true pose, and worst strut residual, per pose."""
    ok = np.all(np.isfinite(p_est), axis=-1) & np.all(np.isfinite(r_est), axis=(-1, -2))
    pe = np.where(ok[:, None], p_est, 0.0)
    re = np.where(ok[:, None, None], r_est, np.eye(3))
    d = frame.distal_joints_world_mm(pe, re) - frame.distal_joints_world_mm(p_true, r_true)
    err = np.max(np.linalg.norm(d, axis=-1), axis=-1)
    res = np.max(np.abs(frame.strut_lengths_mm(pe, re) - lengths), axis=-1)
    return np.where(ok, err, np.inf), np.where(ok, res, np.inf)


def print_env(args: argparse.Namespace) -> None:
    print("== environment " + "=" * 70)
    print(f"python {platform.python_version()}  numpy {np.__version__}  scipy {scipy.__version__}")
    for pkg in ("basic-robotics", "numba", "threadpoolctl"):
        try:
            print(f"{pkg} {importlib.metadata.version(pkg)}", end="  ")
        except importlib.metadata.PackageNotFoundError:
            print(f"{pkg} (not installed)", end="  ")
    print()
    print(f"platform {platform.platform()}  cpus {os.cpu_count()}  loadavg {os.getloadavg()}")
    keys = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
    print("env: " + ", ".join(f"{k}={os.environ.get(k, '-')}" for k in keys))
    try:
        from threadpoolctl import threadpool_info

        for info in threadpool_info():
            print(
                "threadpool: "
                + ", ".join(
                    f"{k}={info.get(k)}"
                    for k in (
                        "user_api",
                        "internal_api",
                        "version",
                        "num_threads",
                        "threading_layer",
                        "architecture",
                    )
                )
            )
    except ImportError:
        print("threadpoolctl not installed (pip install threadpoolctl)")
    print(f"settings: {vars(args)}")


# ----------------------------------------------------------------------------- section 1


def bench_direct(args: argparse.Namespace, frame: Frame) -> list[Row]:
    rng = np.random.default_rng(args.seed)
    p_true, r_true, p_guess, r_guess = random_poses(rng, args.n)
    lengths = frame.strut_lengths_mm(p_true, r_true)
    cond = condition_number(frame, p_true, r_true)
    n = args.n
    print()
    print("== 1. direct kinematics " + "=" * 61)
    print(
        f"{n} random poses, 100 mm equilateral 3-3 frame; struts {lengths.min():.1f}-"
        f"{lengths.max():.1f} mm; Jacobian condition {cond.min():.2f}-{cond.max():.2f}; "
        "guesses up to 3 mm/axis and 3 deg away"
    )
    rows: list[Row] = []

    def run(
        row: Row, repeats: int, once: Callable[[], tuple[np.ndarray, np.ndarray] | float]
    ) -> None:
        out: dict[str, object] = {}

        def body() -> float | None:
            result = once()
            if isinstance(result, float):
                return result
            out["r"] = result
            return None

        for _ in range(repeats):
            row.per_solve_us.append(_timed(body) / n * 1e6)
        rows.append(row)

    # (a) ours, one pose at a time
    est_p, est_r = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)

    def ours_single() -> tuple[np.ndarray, np.ndarray]:
        for i in range(n):
            try:
                est_p[i], est_r[i] = solve_pose(frame, lengths[i], p_guess[i], r_guess[i])
            except FixatorError:
                est_p[i] = np.nan
        return est_p, est_r

    row = Row(OURS_SINGLE)
    run(row, args.repeats, ours_single)
    row.error_mm, row.residual_mm = evaluate(frame, est_p, est_r, p_true, r_true, lengths)

    # (b) ours, vectorised
    batch: dict[str, np.ndarray] = {}

    def ours_batch() -> tuple[np.ndarray, np.ndarray]:
        poses = solve_poses(frame, lengths, p_guess, r_guess)
        batch["p"], batch["r"], batch["it"] = poses.position_mm, poses.rotation, poses.iterations
        return poses.position_mm, poses.rotation

    row = Row(OURS_BATCH)
    run(row, args.repeats * 3, ours_batch)
    row.error_mm, row.residual_mm = evaluate(frame, batch["p"], batch["r"], p_true, r_true, lengths)
    it = batch["it"]
    row.note = f"Newton iterations {it.min()}-{it.max()}, mean {it.mean():.2f}"

    # (c) fsolve, finite-difference and analytic Jacobian
    for analytic in (False, True):
        fs = FsolveBaseline(frame, analytic_jacobian=analytic)
        fp, fr = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
        flags = np.zeros(n, dtype=bool)

        def fs_all(fs: FsolveBaseline = fs, fp: np.ndarray = fp, fr: np.ndarray = fr,
                   flags: np.ndarray = flags) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
            for i in range(n):
                fp[i], fr[i], flags[i] = fs.solve(lengths[i], p_guess[i], r_guess[i])
            return fp, fr

        label = "analytic fprime" if analytic else "finite-diff J"
        row = Row(f"scipy fsolve, {label}, xtol={FSOLVE_XTOL:g}")
        run(row, args.repeats, fs_all)
        row.error_mm, row.residual_mm = evaluate(frame, fp, fr, p_true, r_true, lengths)
        row.note = f"fsolve ier==1 for {int(flags.sum())}/{n}"

    # (d) basic-robotics
    tight, default, version = load_basic_robotics(frame)
    if tight is None or default is None:
        rows.append(Row(f"basic-robotics {version}", note="skipped"))
        return rows
    x0s = np.array([BasicRobotics.taa(p_guess[i], r_guess[i]) for i in range(n)])
    lens_c = [np.ascontiguousarray(lengths[i]) for i in range(n)]
    for br, label, reps in (
        (tight, f"tol_f={BR_TOL_F_MM2:g} mm^2, tol_a off", args.repeats),
        (default, "library default tol_f=tol_a=5e-6", max(2, args.repeats // 2)),
    ):
        bp, brr = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)

        def br_api(br: BasicRobotics = br, bp: np.ndarray = bp, brr: np.ndarray = brr) -> float:
            spent = 0.0
            for i in range(n):
                br.set_guess(x0s[i])  # not timed: FK starts from the platform's current pose
                t0 = time.perf_counter()
                bp[i], brr[i] = br.api(lens_c[i])
                spent += time.perf_counter() - t0
            return spent

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            row = Row(f"basic-robotics {version} SP.FK, {label}")
            run(row, reps, br_api)
        row.error_mm, row.residual_mm = evaluate(frame, bp, brr, p_true, r_true, lengths)
        row.note = "time excludes the SP.IK(guess) call that sets the start"

        kp, kr = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
        iters = np.zeros(n, dtype=int)

        def br_kernel(br: BasicRobotics = br, kp: np.ndarray = kp, kr: np.ndarray = kr,
                      iters: np.ndarray = iters) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
            for i in range(n):
                x, iters[i] = br.kernel(lens_c[i], x0s[i])
                kp[i] = x[:3]
                kr[i] = _rodrigues(x[3:])  # same exp map as the library's MatrixExp3
            return kp, kr

        row = Row(f"basic-robotics numba SPFKinSpaceR, {label}")
        run(row, args.repeats, br_kernel)
        row.error_mm, row.residual_mm = evaluate(frame, kp, kr, p_true, r_true, lengths)
        row.note = (
            f"iterations {iters.min()}-{iters.max()}, mean {iters.mean():.1f}; "
            f"{int((iters >= br.max_iterations).sum())} hit the cap {br.max_iterations}"
        )
    return rows


def print_rows(rows: list[Row], n: int) -> None:
    single = statistics.median(next(r for r in rows if r.name == OURS_SINGLE).per_solve_us)
    batch = statistics.median(next(r for r in rows if r.name == OURS_BATCH).per_solve_us)
    w = max(len(r.name) for r in rows)
    print(
        f"{'solver':{w}s} {'us/solve':>9s} {'min':>9s} {'/single':>8s} {'/batch':>8s} "
        f"{'worst err mm':>12s} {'conv':>9s} {'err<1e-9':>9s}"
    )
    print(f"{'':{w}s} {'median':>9s}")
    for r in rows:
        if not r.per_solve_us:
            print(f"{r.name:{w}s} {r.note}")
            continue
        med = statistics.median(r.per_solve_us)
        assert r.error_mm is not None and r.residual_mm is not None
        conv = int(np.sum(r.residual_mm < TOLERANCE_MM))
        good = int(np.sum(r.error_mm < TARGET_ERROR_MM))
        print(
            f"{r.name:{w}s} {med:9.2f} {min(r.per_solve_us):9.2f} {med / single:8.2f} "
            f"{med / batch:8.1f} {np.max(r.error_mm):12.3g} {conv:4d}/{n:<4d} {good:4d}/{n:<4d}"
        )
        if r.note:
            print(f"{'':4s}{r.note}")
    print(
        f"'/single', '/batch' = median time over the median of '{OURS_SINGLE}' and of "
        f"'{OURS_BATCH}'\n(>1: slower than ours); 'conv' = max |dL| < {TOLERANCE_MM:g} mm; "
        "'err' = max distal-joint displacement from the true pose, mm."
    )


# ----------------------------------------------------------------------------- section 2


Solver = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple]


def sequential(
    solve: Solver, lengths: np.ndarray, p0: np.ndarray, r0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Poses at rows 1..n of ``lengths``, each solve warm-started from the previous pose."""
    ps, rs = [p0], [r0]
    for i in range(1, lengths.shape[0]):
        p, r = solve(lengths[i], ps[-1], rs[-1])[:2]
        ps.append(p)
        rs.append(r)
    return np.array(ps), np.array(rs)


def bench_plan(args: argparse.Namespace) -> dict[str, float]:
    frame = paper.frame("example3")
    meas = paper.measurements("example3")
    print()
    print("== 2. whole plan, paper Example 3 " + "=" * 51)
    print(
        f"{'what':72s} {'median ms':>10s} {'min ms':>9s} {'runs':>5s} {'err vs plan':>12s} "
        f"{'max |dL|':>9s}"
    )
    results: dict[str, float] = {}
    tight, _default, version = load_basic_robotics(frame)
    solvers: list[tuple[str, Solver, int]] = [
        ("ours solve_pose", lambda L, p, r: solve_pose(frame, L, p, r), 1),
        ("scipy fsolve, finite-diff J", FsolveBaseline(frame, False).solve, 1),
        ("scipy fsolve, analytic fprime", FsolveBaseline(frame, True).solve, 1),
    ]
    if tight is not None:

        def br_kernel(L: np.ndarray, p: np.ndarray, r: np.ndarray) -> tuple:
            x, _ = tight.kernel(np.ascontiguousarray(L), BasicRobotics.taa(p, r))
            return x[:3], _rodrigues(x[3:])

        def br_api(L: np.ndarray, p: np.ndarray, r: np.ndarray) -> tuple:
            tight.set_guess(BasicRobotics.taa(p, r))
            return tight.api(np.ascontiguousarray(L))

        solvers.append(("basic-robotics SPFKinSpaceR (numba kernel)", br_kernel, 1))
        solvers.append(("basic-robotics SP.IK(guess) + SP.FK", br_api, 5))
    for steps in (10, 100):
        plan = plan_correction(frame, meas, plan_options(steps))
        for label, key, options in (
            ("whole plan, no mode counts", f"plan{steps}", plan_options(steps)),
            (
                "with the mode count of every step",
                f"plan{steps}:modes",
                plan_options(steps, count_modes=True),
            ),
        ):
            for _ in range(5):
                plan_correction(frame, meas, options)  # warm-up

            def whole(options: CorrectionOptions = options) -> None:
                plan_correction(frame, meas, options)

            times = [_timed(whole) for _ in range(args.plan_runs)]
            med = statistics.median(times) * 1e3
            results[key] = med
            print(
                f"{f'plan_correction(example3, {steps}) - {label}':72s} {med:10.3f} "
                f"{min(times) * 1e3:9.3f} {args.plan_runs:5d}"
            )
        mo = plan.motion
        lengths, p_plan, r_plan = mo.lengths_mm, mo.position_mm, mo.rotation
        for name, solve, divisor in solvers:
            runs = max(5, args.plan_runs // divisor)
            holder: dict[str, tuple[np.ndarray, np.ndarray]] = {}

            def body(
                solve: Solver = solve,
                holder: dict[str, tuple[np.ndarray, np.ndarray]] = holder,
                lengths: np.ndarray = lengths,
                p0: np.ndarray = p_plan[0],
                r0: np.ndarray = r_plan[0],
            ) -> None:
                holder["r"] = sequential(solve, lengths, p0, r0)

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                times = [_timed(body) for _ in range(runs)]
            ps, rs = holder["r"]
            err, res = evaluate(frame, ps, rs, p_plan, r_plan, lengths)
            med = statistics.median(times) * 1e3
            results[f"seq{steps}:{name}"] = med
            print(
                f"{f'  {steps} steps DK only, warm-started: {name}':72s} {med:10.3f} "
                f"{min(times) * 1e3:9.3f} {runs:5d} {err.max():12.2g} {res.max():9.2g}"
            )
    print(
        "'DK only' = direct kinematics of the plan's strut lengths, step by step, each solve "
        "starting\nfrom the previous step's pose (no mounting, checks or diagnostics); "
        "'err vs plan' = worst\ndistal-joint distance from plan_correction's poses, mm."
    )
    return results


# ----------------------------------------------------------------------------- profile


def profile(args: argparse.Namespace) -> None:
    frame = paper.frame("example3")
    meas = paper.measurements("example3")
    print()
    print("== profile " + "=" * 74)
    for label, fn, reps in (
        (
            "plan_correction(example3, 100)",
            lambda: plan_correction(frame, meas, plan_options(100)),
            300,
        ),
        (
            "solve_pose (one pose, 3 mm / 3 deg guess)",
            lambda: solve_pose(
                frame,
                frame.strut_lengths_mm([5.0, -3.0, 200.0], rot_matrix(0.1, -0.05, 1.0)),
                [8.0, -1.0, 198.0],
                rot_matrix(0.12, -0.03, 1.04),
            ),
            3000,
        ),
    ):
        for _ in range(20):
            fn()
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(reps):
            fn()
        prof.disable()
        buf = io.StringIO()
        stats = pstats.Stats(prof, stream=buf)
        print(f"-- {label}: {reps} calls, {stats.total_tt / reps * 1e6:.0f} us/call under cProfile")
        stats.sort_stats("tottime").print_stats(14)
        stats.sort_stats("cumulative").print_stats(14)
        text = buf.getvalue()
        print("\n".join(line for line in text.splitlines() if line.strip()))

    # Building blocks of one Newton iteration, without the profiler's overhead.
    print("-- cost of solve_poses' building blocks per call (median of 7 x 2000 calls), us")
    rng = np.random.default_rng(1)
    print(f"{'block':44s} {'N=1':>9s} {'N=101':>9s} {'N=1000':>9s}")
    blocks: dict[str, list[float]] = {}
    for n in (1, 101, 1000):
        p, r, pg, rg = random_poses(rng, n)
        lens = frame.strut_lengths_mm(p, r)
        j = jacobian(frame, p, r)
        res = lens - frame.strut_lengths_mm(pg, rg)
        w = rng.normal(size=(n, 3)) * 0.01
        cases = {
            "frame.strut_lengths_mm": lambda p=p, r=r: frame.strut_lengths_mm(p, r),
            "forward.jacobian": lambda p=p, r=r: jacobian(frame, p, r),
            "np.linalg.solve (6x6 batched)": lambda j=j, res=res: np.linalg.solve(
                j, res[..., None]
            ),
            "rotation.exp_so3": lambda w=w: exp_so3(w),
            "exp_so3(w) @ R": lambda w=w, r=r: exp_so3(w) @ r,
            "solve_poses (whole solve, 3 mm / 3 deg)": lambda lens=lens, pg=pg, rg=rg: solve_poses(
                frame, lens, pg, rg
            ),
        }
        reps = 2000 if n < 1000 else 200
        for name, fn in cases.items():
            t = timeit.repeat(fn, number=reps, repeat=7)
            blocks.setdefault(name, []).append(statistics.median(t) / reps * 1e6)
    for name, vals in blocks.items():
        print(f"{name:44s} " + " ".join(f"{v:9.1f}" for v in vals))


# ----------------------------------------------------------------------------- main


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="random poses (default 1000)")
    ap.add_argument("--repeats", type=int, default=7, help="timed repeats per solver (default 7)")
    ap.add_argument("--plan-runs", type=int, default=60, help="timed plans per size (default 60)")
    ap.add_argument("--seed", type=int, default=20240601)
    ap.add_argument("--quick", action="store_true", help="n=200, repeats=3, plan-runs=50")
    ap.add_argument("--profile", action="store_true", help="also cProfile our solver and plan")
    args = ap.parse_args()
    if args.quick:
        args.n, args.repeats, args.plan_runs = 200, 3, 50
    args.plan_runs = max(args.plan_runs, 50)
    print_env(args)

    frame = Frame.from_triangles([100.0] * 3, [100.0] * 3)
    # Warm-up: numba compiles (or loads its cache) on the first call; numpy/scipy paths too.
    tight, _d, _v = load_basic_robotics(frame)
    if tight is not None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p, r = np.array([0.0, 0.0, 200.0]), rot_matrix(0.0, 0.0, 1.0)
            lens = frame.strut_lengths_mm(p, r)
            tight.kernel(lens, BasicRobotics.taa(p + 1, r))
            tight.set_guess(BasicRobotics.taa(p + 1, r))
            tight.api(lens)

    rows = bench_direct(args, frame)
    print_rows(rows, args.n)
    plan = bench_plan(args)

    print()
    print("== targets " + "=" * 74)
    meds = {r.name: statistics.median(r.per_solve_us) for r in rows if r.per_solve_us}
    single = meds[OURS_SINGLE]
    batched = meds[OURS_BATCH]
    worst = max(float(np.max(r.error_mm)) for r in rows[:2] if r.error_mm is not None)
    ok = "MET" if plan["plan100"] < TARGET_PLAN_MS else "NOT MET"
    print(f"100-step plan < {TARGET_PLAN_MS} ms: median {plan['plan100']:.3f} ms -> {ok}")
    for k, v in meds.items():
        if k.startswith("scipy fsolve"):
            print(
                f">= {TARGET_SPEEDUP:g}x vs {k}: solve_pose {v / single:.1f}x "
                f"({'MET' if v / single >= TARGET_SPEEDUP else 'NOT MET'}), solve_poses batched "
                f"{v / batched:.1f}x ({'MET' if v / batched >= TARGET_SPEEDUP else 'NOT MET'})"
            )
    print(
        f"errors < {TARGET_ERROR_MM:g} mm: ours worst {worst:.3g} mm -> "
        f"{'MET' if worst < TARGET_ERROR_MM else 'NOT MET'}"
    )
    print(f"loadavg at end {os.getloadavg()} (machine shared: 2 cores, other jobs running)")
    if args.profile:
        profile(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
