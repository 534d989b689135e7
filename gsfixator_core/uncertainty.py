"""How sure the correction is: where the bone ends up when the measurements are a little off.

Every measurement carries an error. A plan made from slightly wrong measurements drives the
real frame to slightly wrong final lengths, and the bone stops short of the target. This
module estimates by how much, with a seeded Monte Carlo:

- the **truth** is the measured values (:func:`gsfixator_core.mounting_solution` of them:
  the real bone geometry, the real corrected pose);
- a **trial** draws independent normal errors for every measurement its mounting case uses
  (:func:`gsfixator_core.inputs.measurements.case_values`), plans from the perturbed values
  (the same equation groups, broadcast over the trials: :func:`mounting_geometry`) and
  takes that plan's final strut lengths;
- the true frame is driven to those lengths (the start, the mounting lengths or the frame's
  readings, does not enter: the final lengths alone fix the final pose of the assembly mode
  the correction follows), and its pose found by Newton (all trials in one batch,
  :func:`gsfixator_core.solve_poses`). The frame is the same in every trial (only the
  measurements of the bone in it are off), so the trial's lengths hold the corrected pose the
  trial planned: Newton starts there and confirms it to the rounding, where a start at the
  true corrected pose spent four iterations finding it again;
- there, ``residual_mm`` is the distance between the distal fragment end ``G1'`` and the
  proximal fragment end ``K`` (the fracture opening ``KG1'``, eq 11, which the correction
  should close), and ``residual_deg`` the angle between where the distal bone frame ends up
  and where it should (eq 74; axial rotation included).

Each residual is summarised by its median and 95th percentile over the trials. The struts'
graduation is left out (the plan reports that rounding on its own): with no measurement error
both residuals are zero.

Which measurement matters: first-order sensitivities by central finite differences (a step
of ``SENSITIVITY_STEP`` standard deviations, in the same batch as the trials), each
measurement's variance ``(sd_i |d residual / d m_i|)^2`` of the residual vector (the opening
in mm, the rotation vector in deg) and its share of the sum (below ``SHARE_FLOOR``, rounding,
reported as 0). Some measurements have no share by the model's own equations: the opening
``e_*`` of case 1 and ``h_0`` of cases 2 and 3 place only the mounting pose, which the final
lengths do not depend on, and in case 1 ``delta_Ax`` only the mounting too (the corrected
ring is ``Rz(delta_0)``, eqs 30-32).

Default standard deviations (``MEASUREMENT_SD``), to be overridden per measurement by what
a centre knows of its own imaging:

- lengths and offsets (``c_L``, ``b``, ``b_L``, ``q_*``, ``r_*``, ``e_*``, ``h_0``): 1 mm.
  On calibrated radiographs hexapod mounting parameters came within 1-2 mm of the values
  measured on the frame (SpatialCAD on a Sawbone two-ring frame: Bone Joint J Orthop Proc
  94-B SUPP XXXIX, BOA 2011-044, doi:10.1302/1358-992X.94BSUPP_XXXIX.BOA2011-044), and
  calibrated radiographs and image-intensifier images differed only slightly from caliper
  measurements (Gessmann et al., BMC Musculoskelet Disord 22, 2021,
  doi:10.1186/s12891-021-04084-0); uncalibrated images do much worse.
- radiographic angles and the ring rotation (``beta_L``, ``beta_AP``, their proximal
  counterparts, ``delta_0``): 1 deg. Lower-limb angles on digital radiographs have a 95 %
  standard error of measurement of about +-1.1 to +-1.4 deg between observers (J Orthop Surg
  Res 18, 2023, doi:10.1186/s13018-023-03552-8), about 0.7 deg as one SD; 1 deg allows for
  imperfectly orthogonal views.
- axial rotation (``delta_Ax``): 3 deg, a judgement. It is estimated clinically or on
  fluoroscopy, which is less reproducible: a fluoroscopic method had a standard error of
  1.3 deg for one determination and methods differed by up to 5.4 deg on one specimen (Acta
  Radiol 30(1):75-80, 1989, doi:10.3109/02841858909177462).

These sources were read as their abstracts; the figures are orders of magnitude for a
default, not a calibration of any one centre.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray, relative_rotation_vectors
from gsfixator_core.inputs.measurements import Measurements, case_values
from gsfixator_core.kinematics.forward import MAX_ITERATIONS, solve_poses_in_groups
from gsfixator_core.kinematics.mounting import Mounting, mounting_geometry, mounting_solution

__all__ = [
    "DEFAULT_TRIALS",
    "MAX_TRIALS",
    "MEASUREMENT_SD",
    "SEED",
    "SENSITIVITY_STEP",
    "SHARE_FLOOR",
    "Percentiles",
    "TrialResiduals",
    "Uncertainty",
    "correction_uncertainty",
    "trial_residuals",
]

#: Trials a plan runs unless told otherwise.
DEFAULT_TRIALS = 1000
#: Most trials a plan may ask for.
MAX_TRIALS = 100_000
#: The seed of every plan's draws: the same request gives the same figures.
SEED = 20_240_229

_LENGTH_SD_MM = 1.0
_ANGLE_SD_DEG = 1.0
_AXIAL_SD_DEG = 3.0

#: Default standard deviation of each measurement's error, by its name in
#: :class:`Measurements` (mm or deg as the name says); sources in the module docstring.
MEASUREMENT_SD: Mapping[str, float] = {
    "beta_L_deg": _ANGLE_SD_DEG,
    "beta_AP_deg": _ANGLE_SD_DEG,
    "beta_L_prox_deg": _ANGLE_SD_DEG,
    "beta_AP_prox_deg": _ANGLE_SD_DEG,
    "delta_0_deg": _ANGLE_SD_DEG,
    "delta_Ax_deg": _AXIAL_SD_DEG,
    "c_L_mm": _LENGTH_SD_MM,
    "b_mm": _LENGTH_SD_MM,
    "b_L_mm": _LENGTH_SD_MM,
    "q_x_mm": _LENGTH_SD_MM,
    "q_y_mm": _LENGTH_SD_MM,
    "r_x_mm": _LENGTH_SD_MM,
    "r_y_mm": _LENGTH_SD_MM,
    "e_x_mm": _LENGTH_SD_MM,
    "e_y_mm": _LENGTH_SD_MM,
    "e_z_mm": _LENGTH_SD_MM,
    "h_0_mm": _LENGTH_SD_MM,
}

#: Finite-difference step of the sensitivities, in standard deviations of the measurement.
SENSITIVITY_STEP = 1e-3

#: The three largest shares are named.
_LARGEST = 3
#: Shares below this are the rounding of the finite differences (the poses are polished to
#: about 1e-13 mm) and are reported as 0.
SHARE_FLOOR = 1e-9
#: Decimals of a share that order the largest (``SHARE_FLOOR``'s): finer digits are rounding.
_SHARE_DIGITS = 9


@dataclass(frozen=True)
class Percentiles:
    """The median and 95th percentile of a residual over the trials (unit of the field)."""

    p50: float
    p95: float


@dataclass(frozen=True, eq=False)
class TrialResiduals:
    """Where the true frame takes the bone with each trial's final lengths.

    Attributes
    ----------
    opening_mm : ndarray, shape (N, 3)
        ``KG1'`` there (eq 11), mm.
    rotation_error_rad : ndarray, shape (N, 3)
        Rotation vector from where the distal bone frame should end to where it does, rad.
    converged : ndarray of bool, shape (N,)
        The trial's lengths hold a pose near the true corrected one; where not, the other
        fields are zero and the trial counts as failed.
    """

    opening_mm: FloatArray
    rotation_error_rad: FloatArray
    converged: np.ndarray

    @property
    def residual_mm(self) -> FloatArray:
        """``|KG1'|``, shape (N,), mm."""
        return np.asarray(np.sqrt((self.opening_mm**2).sum(axis=-1)))

    @property
    def residual_deg(self) -> FloatArray:
        """The angle of the rotation error, shape (N,), deg."""
        return np.asarray(np.degrees(np.sqrt((self.rotation_error_rad**2).sum(axis=-1))))


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """How far from the target the correction may end, given the measurements' errors.

    Attributes
    ----------
    trials : int
        Monte Carlo trials drawn.
    seed : int
        The seed of the draws (``SEED``).
    residual_mm : Percentiles
        Distance between the distal and the proximal fragment end after the correction, mm.
    residual_deg : Percentiles
        Angle between where the distal bone frame ends up and where it should, deg.
    sd : dict of str to float
        The standard deviation used for each measurement the case uses, mm or deg as named.
    share_mm, share_deg : dict of str to float
        Each measurement's first-order share of the variance of each residual (fractions
        summing to 1; all 0 when no measurement moves the residual).
    largest_mm, largest_deg : tuple of str
        The (up to) three measurements with the largest shares, largest first.
    failed_trials : int
        Trials whose final lengths hold no pose near the true corrected one (left out of the
        percentiles).
    """

    trials: int
    seed: int
    residual_mm: Percentiles
    residual_deg: Percentiles
    sd: dict[str, float]
    share_mm: dict[str, float]
    share_deg: dict[str, float]
    largest_mm: tuple[str, ...]
    largest_deg: tuple[str, ...]
    failed_trials: int


def _drive_truth(
    frame: Frame, truth: Mounting, case: int, values: Mapping[str, FloatArray], n: int
) -> TrialResiduals:
    """The true frame at the final lengths of ``n`` plans from ``values`` (each (n,) or
    scalar), found by Newton from each plan's own corrected pose (module docstring)."""
    g = mounting_geometry(case, values)
    planned_p = np.broadcast_to(g.final_position_mm, (n, 3)).copy()
    planned_r = np.broadcast_to(g.final_rotation, (n, 3, 3)).copy()
    lengths = frame.strut_lengths_mm(planned_p, planned_r)
    finite = np.all(np.isfinite(lengths), axis=-1) & np.all(lengths > 0.0, axis=-1)
    lengths[~finite] = truth.final_lengths_mm
    planned_p[~finite] = truth.final_position_mm
    planned_r[~finite] = truth.final_rotation
    p, r, converged = solve_poses_in_groups(
        frame,
        lengths,
        planned_p,
        planned_r,
        np.arange(n),
        max_iterations_together=MAX_ITERATIONS,
    )
    converged &= finite
    opening = truth.fracture_opening_mm(p, r)
    rotation_error = relative_rotation_vectors(truth.final_rotation, r)
    opening[~converged] = 0.0
    rotation_error[~converged] = 0.0
    return TrialResiduals(opening, rotation_error, converged)


def _standard_deviations(m: Measurements, sd: Mapping[str, float] | None) -> dict[str, float]:
    """The SD of each measurement the case uses: ``sd`` where given, else the default."""
    given = {} if sd is None else dict(sd)
    return {name: float(given.get(name, MEASUREMENT_SD[name])) for name in case_values(m)}


#: Most trials whose standard normal draws are kept between plans (about 1.4 MB for the
#: largest case's measurements); more are drawn afresh each time.
_KEPT_DRAWS_TRIALS = 10_000


@lru_cache(maxsize=8)
def _standard_normals(seed: int, trials: int, count: int) -> FloatArray:
    """Seeded independent standard normal draws, shape (trials, count), read-only: every plan
    of the same seed, trials and number of measurements draws the same, so they are drawn
    once."""
    draws = np.random.default_rng(seed).standard_normal((trials, count))
    draws.flags.writeable = False
    return draws


def _errors(sds: Mapping[str, float], trials: int, seed: int) -> FloatArray:
    """The trials' measurement errors, column k the k-th measurement of ``sds``: normal,
    independent, seeded, shape (trials, K)."""
    if trials <= _KEPT_DRAWS_TRIALS:
        draws = _standard_normals(seed, trials, len(sds))
    else:
        draws = np.random.default_rng(seed).standard_normal((trials, len(sds)))
    out: FloatArray = draws * np.array(list(sds.values()))
    return out


def trial_residuals(
    frame: Frame,
    measurements: Measurements,
    *,
    trials: int,
    sd: Mapping[str, float] | None = None,
    seed: int = SEED,
) -> TrialResiduals:
    """The residuals of ``trials`` seeded trials (module docstring), one row each.

    Parameters
    ----------
    frame : Frame
    measurements : Measurements
        The truth.
    trials : int
        N.
    sd : mapping of str to float, optional
        Standard deviations by measurement name, mm or deg; others from ``MEASUREMENT_SD``.
    seed : int
    """
    truth = mounting_solution(frame, measurements)
    values = case_values(measurements)
    errors = _errors(_standard_deviations(measurements, sd), trials, seed)
    perturbed = {name: value + errors[:, k] for k, (name, value) in enumerate(values.items())}
    return _drive_truth(frame, truth, measurements.mounting_case, perturbed, trials)


def _shares(variance: FloatArray, names: list[str]) -> tuple[dict[str, float], tuple[str, ...]]:
    """Shares of a summed variance and the names of the largest."""
    total = float(variance.sum())
    share = variance / total if total > 0.0 else np.zeros_like(variance)
    share = np.where(share < SHARE_FLOOR, 0.0, share)
    share = share / share.sum() if share.sum() > 0.0 else share
    # Shares equal to the finite differences' rounding (e.g. q_x and q_y of a symmetric frame)
    # are a tie, named in the measurements' order, not in the order of their last digits.
    order = [
        int(k) for k in np.argsort(-np.round(share, _SHARE_DIGITS), kind="stable") if share[k] > 0.0
    ]
    return (
        {name: float(s) for name, s in zip(names, share, strict=True)},
        tuple(names[k] for k in order[:_LARGEST]),
    )


def correction_uncertainty(
    frame: Frame,
    measurements: Measurements,
    *,
    trials: int = DEFAULT_TRIALS,
    sd: Mapping[str, float] | None = None,
    truth: Mounting | None = None,
) -> Uncertainty:
    """How sure the correction is: the residuals' percentiles and each measurement's share.

    The ``trials`` Monte Carlo trials and the ``2 K`` finite-difference plans of the ``K``
    measurements with a non-zero SD run as one batch: one :func:`mounting_geometry`, one
    batched Newton.

    Parameters
    ----------
    frame : Frame
    measurements : Measurements
        The truth.
    trials : int
        Monte Carlo trials, at least 1.
    sd : mapping of str to float, optional
        Standard deviations by measurement name (mm or deg as named); the others from
        ``MEASUREMENT_SD``.
    truth : Mounting, optional
        ``mounting_solution(frame, measurements)`` when the caller has it already (the
        planner does): it is not solved a second time.

    Returns
    -------
    Uncertainty

    Raises
    ------
    InvalidInputError
        ``trials`` below 1 (``uncertainty_trials``), or the errors of
        :func:`gsfixator_core.mounting_solution` for the measurements.
    """
    if trials < 1:
        raise InvalidInputError(
            f"the Monte Carlo needs at least one trial, got {trials}", field="uncertainty_trials"
        )
    if truth is None:
        truth = mounting_solution(frame, measurements)
    values = case_values(measurements)
    names = list(values)
    sds = _standard_deviations(measurements, sd)
    varied = [k for k, name in enumerate(names) if sds[name] > 0.0]
    # Rows: the trials, then for each varied measurement +h and -h, the others unperturbed.
    steps = np.zeros((2 * len(varied), len(names)))
    for row, k in enumerate(varied):
        h = SENSITIVITY_STEP * sds[names[k]]
        steps[2 * row, k], steps[2 * row + 1, k] = h, -h
    offsets = np.concatenate([_errors(sds, trials, SEED), steps])
    n = offsets.shape[0]
    batch = {name: values[name] + offsets[:, k] for k, name in enumerate(names)}
    res = _drive_truth(frame, truth, measurements.mounting_case, batch, n)

    ok = res.converged[:trials]
    mm, deg = res.residual_mm[:trials][ok], res.residual_deg[:trials][ok]

    var_mm = np.zeros(len(names))
    var_deg = np.zeros(len(names))
    for row, k in enumerate(varied):
        a, b = trials + 2 * row, trials + 2 * row + 1
        if not (res.converged[a] and res.converged[b]):
            continue  # a step of a thousandth of an SD: only a singular target gets here
        h = 2.0 * SENSITIVITY_STEP * sds[names[k]]
        d_open = (res.opening_mm[a] - res.opening_mm[b]) / h
        d_rot = np.degrees(res.rotation_error_rad[a] - res.rotation_error_rad[b]) / h
        var_mm[k] = sds[names[k]] ** 2 * float(d_open @ d_open)
        var_deg[k] = sds[names[k]] ** 2 * float(d_rot @ d_rot)
    share_mm, largest_mm = _shares(var_mm, names)
    share_deg, largest_deg = _shares(var_deg, names)

    # Both residuals' percentiles in one call (the same trials converged for both).
    p50, p95 = (
        np.percentile(np.stack([mm, deg]), [50.0, 95.0], axis=1) if mm.size else np.zeros((2, 2))
    )

    return Uncertainty(
        trials=trials,
        seed=SEED,
        residual_mm=Percentiles(float(p50[0]), float(p95[0])),
        residual_deg=Percentiles(float(p50[1]), float(p95[1])),
        sd=sds,
        share_mm=share_mm,
        share_deg=share_deg,
        largest_mm=largest_mm,
        largest_deg=largest_deg,
        failed_trials=int(trials - ok.sum()),
    )
