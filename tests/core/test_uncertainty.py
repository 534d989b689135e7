"""How sure the correction is (gsfixator_core.uncertainty): the seeded Monte Carlo against
an independent first-order estimate, and the properties its figures must have."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gsfixator_core import (
    MEASUREMENT_SD,
    CorrectionOptions,
    InvalidInputError,
    Measurements,
    correction_uncertainty,
    mounting_solution,
    plan_correction,
    solve_pose,
)
from gsfixator_core.geometry.rotation import relative_rotation_vectors
from gsfixator_core.inputs.measurements import case_values
from gsfixator_core.uncertainty import _shares, trial_residuals
from tests.core import paper

#: A tenth of the default errors: small enough for the first-order estimate to hold.
SMALL = 0.1


def small_sd(m: Measurements) -> dict[str, float]:
    return {name: SMALL * MEASUREMENT_SD[name] for name in case_values(m)}


def _first_order(example: str, sd: dict[str, float]) -> tuple[float, float]:
    """Root-mean-square residuals (mm, deg) of the linearised model, computed here with the
    single-plan API only: for each measurement a central difference of the true frame's
    final pose (``solve_pose`` of the perturbed plan's final lengths, from the true final
    pose), the opening and the rotation vector there, combined in quadrature."""
    frame, m = paper.frame(example), paper.measurements(example)
    truth = mounting_solution(frame, m)
    var_mm = var_deg = 0.0
    for name, s in sd.items():
        h = 1e-4 * MEASUREMENT_SD[name]
        ends = []
        for sign in (1.0, -1.0):
            plan = mounting_solution(frame, replace(m, **{name: getattr(m, name) + sign * h}))
            p, r = solve_pose(
                frame, plan.final_lengths_mm, truth.final_position_mm, truth.final_rotation
            )
            ends.append(
                (
                    truth.fracture_opening_mm(p, r),
                    np.degrees(relative_rotation_vectors(truth.final_rotation, r)),
                )
            )
        d_open = (ends[0][0] - ends[1][0]) / (2 * h)
        d_rot = (ends[0][1] - ends[1][1]) / (2 * h)
        var_mm += s**2 * float(d_open @ d_open)
        var_deg += s**2 * float(d_rot @ d_rot)
    return float(np.sqrt(var_mm)), float(np.sqrt(var_deg))


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_monte_carlo_agrees_with_the_first_order_estimate_for_small_errors(example: str) -> None:
    frame, m = paper.frame(example), paper.measurements(example)
    sd = small_sd(m)
    res = trial_residuals(frame, m, trials=4000, sd=sd)
    assert res.converged.all()
    rms_mm = float(np.sqrt(np.mean(res.residual_mm**2)))
    rms_deg = float(np.sqrt(np.mean(res.residual_deg**2)))
    expect_mm, expect_deg = _first_order(example, sd)
    assert rms_mm == pytest.approx(expect_mm, rel=0.10)
    assert rms_deg == pytest.approx(expect_deg, rel=0.10)


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_the_shares_are_the_first_order_variances_of_each_measurement(example: str) -> None:
    frame, m = paper.frame(example), paper.measurements(example)
    u = correction_uncertainty(frame, m, trials=10)
    total_mm, total_deg = _first_order(example, dict(u.sd))
    for name, s in u.sd.items():
        alone_mm, alone_deg = _first_order(example, {name: s})
        assert u.share_mm[name] == pytest.approx(alone_mm**2 / total_mm**2, abs=1e-6)
        assert u.share_deg[name] == pytest.approx(alone_deg**2 / total_deg**2, abs=1e-6)
    assert sum(u.share_mm.values()) == pytest.approx(1.0)
    # largest first; shares equal to 1e-9 (a symmetric frame's q_x and q_y) in the order of
    # the measurements (sorted is stable)
    ranked = sorted(u.share_mm, key=lambda k: -round(u.share_mm[k], 9))
    assert u.largest_mm == tuple(ranked[:3])


def test_errors_the_model_does_not_see_have_no_share() -> None:
    """Case 1's opening and cases 2-3's h_0 place only the mounting; the final lengths, and
    so the residual, do not depend on them."""
    for example, names in (
        ("example1", ("e_x_mm", "e_y_mm", "e_z_mm", "delta_Ax_deg")),
        ("example2", ("h_0_mm",)),
        ("example3", ("h_0_mm",)),
    ):
        u = correction_uncertainty(paper.frame(example), paper.measurements(example), trials=10)
        for name in names:
            assert u.share_mm[name] == 0.0
            assert u.share_deg[name] == 0.0


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_zero_errors_leave_no_residual(example: str) -> None:
    m = paper.measurements(example)
    zero = {name: 0.0 for name in case_values(m)}
    u = correction_uncertainty(paper.frame(example), m, trials=200, sd=zero)
    assert u.residual_mm.p95 < 1e-9
    assert u.residual_deg.p95 < 1e-9
    assert u.largest_mm == () and u.largest_deg == ()
    assert set(u.share_mm.values()) == {0.0}


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_doubling_every_error_roughly_doubles_the_median(example: str) -> None:
    frame, m = paper.frame(example), paper.measurements(example)
    base = {name: MEASUREMENT_SD[name] for name in case_values(m)}
    once = correction_uncertainty(frame, m, sd=base)
    twice = correction_uncertainty(frame, m, sd={k: 2 * v for k, v in base.items()})
    assert twice.residual_mm.p50 / once.residual_mm.p50 == pytest.approx(2.0, rel=0.05)
    assert twice.residual_deg.p50 / once.residual_deg.p50 == pytest.approx(2.0, rel=0.05)


def test_the_same_request_gives_the_same_figures() -> None:
    frame, m = paper.frame("example3"), paper.measurements("example3")
    options = replace(paper.options(10), uncertainty_trials=500)
    a = plan_correction(frame, m, options).uncertainty
    b = plan_correction(frame, m, options).uncertainty
    assert a is not None and b is not None
    assert (a.residual_mm, a.residual_deg, a.share_mm, a.share_deg) == (
        b.residual_mm,
        b.residual_deg,
        b.share_mm,
        b.share_deg,
    )
    assert a.trials == 500 and a.failed_trials == 0
    assert a.residual_mm.p50 < a.residual_mm.p95


def test_every_plan_carries_its_uncertainty_unless_told_not_to() -> None:
    frame, m = paper.frame("example1"), paper.measurements("example1")
    assert plan_correction(frame, m, paper.options(10)).uncertainty is not None
    off = replace(paper.options(10), uncertainty_trials=0)
    assert plan_correction(frame, m, off).uncertainty is None


def test_an_sd_overrides_that_measurement_only() -> None:
    frame, m = paper.frame("example2"), paper.measurements("example2")
    u = correction_uncertainty(frame, m, trials=10, sd={"delta_Ax_deg": 0.5})
    assert u.sd["delta_Ax_deg"] == 0.5
    assert u.sd["beta_L_deg"] == MEASUREMENT_SD["beta_L_deg"]
    assert set(u.sd) == set(case_values(m))


@pytest.mark.parametrize(
    ("options", "field"),
    [
        (CorrectionOptions(uncertainty_trials=-1), "uncertainty_trials"),
        (CorrectionOptions(uncertainty_trials=10**7), "uncertainty_trials"),
        (CorrectionOptions(uncertainty_sd={"beta_X_deg": 1.0}), "uncertainty_sd.beta_X_deg"),
        (CorrectionOptions(uncertainty_sd={"b_mm": -1.0}), "uncertainty_sd.b_mm"),
        (CorrectionOptions(uncertainty_sd={"b_mm": float("inf")}), "uncertainty_sd.b_mm"),
    ],
    ids=["negative", "too many", "unknown measurement", "negative sd", "infinite sd"],
)
def test_uncertainty_options_no_trial_can_have_are_invalid_input(
    options: CorrectionOptions, field: str
) -> None:
    with pytest.raises(InvalidInputError) as info:
        plan_correction(paper.frame("example1"), paper.measurements("example1"), options)
    assert info.value.field == field


def test_shares_equal_to_rounding_are_named_in_the_measurements_order() -> None:
    # q_x and q_y of a frame symmetric about its x-z plane move the residual equally; their
    # finite differences then differ by rounding only (a few 1e-12), which must not choose the
    # names: variances 2, 2 (+ 4e-12 of rounding) and 1 of a total of 5 are shares 0.4, 0.4, 0.2.
    names = ["c_L_mm", "q_x_mm", "q_y_mm"]
    share, largest = _shares(np.array([1.0, 2.0, 2.0 + 4e-12]), names)
    assert largest == ("q_x_mm", "q_y_mm", "c_L_mm")
    assert share["q_x_mm"] == pytest.approx(0.4) and share["c_L_mm"] == pytest.approx(0.2)
