"""The plan's figures and its check-ups as ``Observation`` resources: the path figures, the
residual deformity, the paper's measurements, each recorded check-up."""

from __future__ import annotations

from fhir.resources.R4B.annotation import Annotation
from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.identifier import Identifier
from fhir.resources.R4B.observation import Observation, ObservationComponent
from fhir.resources.R4B.reference import Reference

from service.fhir import codes as c
from service.fhir.bundle_out.elements import (
    concept,
    fhir_date,
    fhir_instant,
    fixator_concept,
    quantity,
)
from service.fhir.bundle_out.request import component, measurement_concept
from service.schemas import Plan
from service.schemas.checkup import CheckupOut
from service.schemas.plan import (
    PaperMeasurements,
    UncertaintyOut,
)


def _figure(code: str) -> CodeableConcept:
    return concept(c.FIGURE_SYSTEM, code, c.FIGURE_DISPLAY[code])


def _measurement_components(
    values: dict[str, float | None], unit: str | None = None
) -> list[ObservationComponent]:
    """One component per measurement (code of the measurement system), in its unit or in
    ``unit``; ``None`` values left out."""
    parts = []
    for field, value in values.items():
        if value is None:
            continue
        code, own = measurement_concept(field)
        parts.append(component(code, valueQuantity=quantity(value, unit or own)))
    return parts


def _residual(
    u: UncertaintyOut, which: str, unit: str, shares: dict[str, float], largest: list[str]
) -> list[ObservationComponent]:
    p = u.residual_mm if which == c.RESIDUAL_DISTANCE else u.residual_deg
    parts = [
        component(_figure("p50"), valueQuantity=quantity(p.p50, unit)),
        component(_figure("p95"), valueQuantity=quantity(p.p95, unit)),
        component(_figure("trials"), valueInteger=u.trials),
        component(_figure("failed_trials"), valueInteger=u.failed_trials),
    ]
    parts += _measurement_components(dict(shares), c.DIMENSIONLESS)
    parts += [
        component(_figure("largest"), valueCodeableConcept=measurement_concept(field)[0])
        for field in largest
    ]
    return parts


def _paper(values: PaperMeasurements) -> dict[str, float | None]:
    return dict(values.model_dump())


def plan_figures(plan: Plan) -> list[tuple[str, list[ObservationComponent], str | None]]:
    """``(code, components, method text)`` of each figure Observation the plan has."""
    found: list[tuple[str, list[ObservationComponent], str | None]] = []
    u = plan.uncertainty
    if u is not None:
        method = f"Seeded Monte Carlo, {u.trials} trials (docs/uncertainty.md)"
        found.append((c.UNCERTAINTY_SD, _measurement_components(dict(u.sd)), method))
        found.append(
            (
                c.RESIDUAL_DISTANCE,
                _residual(u, c.RESIDUAL_DISTANCE, c.MM, u.share_mm, u.largest_mm),
                method,
            )
        )
        found.append(
            (
                c.RESIDUAL_ANGLE,
                _residual(u, c.RESIDUAL_ANGLE, c.DEG, u.share_deg, u.largest_deg),
                method,
            )
        )
    if plan.paper_measurements is not None:
        found.append(
            (c.PAPER_MEASUREMENTS, _measurement_components(_paper(plan.paper_measurements)), None)
        )
    m = plan.mounting_consistency
    if m is not None:
        parts = [
            component(_figure("distance"), valueQuantity=quantity(m.distance_mm, c.MM)),
            component(_figure("angle"), valueQuantity=quantity(m.angle_deg, c.DEG)),
            *_measurement_components(_paper(m.implied_measurements)),
        ]
        for key, value in (m.implied_deformity or {}).items():
            stem, _, unit = key.rpartition("_")
            parts.append(
                component(concept(c.DEFORMITY_SYSTEM, stem), valueQuantity=quantity(value, unit))
            )
        found.append((c.MOUNTING_CONSISTENCY, parts, None))
    return found


def figure_observation(
    plan: Plan,
    code: str,
    parts: list[ObservationComponent],
    method: str | None,
    patient: Reference,
    care_plan: Reference,
) -> Observation:
    """One of the plan's figures (``code``, its ``parts``, how it was found: ``method``) as an
    Observation of ``patient`` with the care plan as its focus."""
    return Observation(
        status="final",
        code=fixator_concept(code),
        subject=patient,
        focus=[care_plan],
        issued=fhir_instant(plan.created_at),
        method=None if method is None else CodeableConcept(text=method),
        component=parts,
    )


def checkup_observation(
    checkup: CheckupOut, patient: Reference, care_plan: Reference
) -> Observation:
    """A recorded check-up as an Observation: its day and step, the strut readings (mm) and
    sizes, the residual distance (mm) and angle (deg), the struts off the plan."""
    parts = [
        component(_figure("day"), valueInteger=checkup.day),
        component(_figure("step"), valueInteger=checkup.step),
        *(
            component(fixator_concept(code), valueQuantity=quantity(value, c.MM))
            for code, value in zip(c.READINGS, checkup.strut_readings_mm, strict=True)
        ),
        *(
            component(fixator_concept(code), valueString=size)
            for code, size in zip(c.SIZES, checkup.strut_sizes, strict=True)
        ),
        component(_figure("distance"), valueQuantity=quantity(checkup.distance_mm, c.MM)),
        component(_figure("angle"), valueQuantity=quantity(checkup.angle_deg, c.DEG)),
        *(
            component(_figure("off_plan_strut"), valueInteger=strut)
            for strut in checkup.off_plan_struts
        ),
    ]
    return Observation(
        identifier=[Identifier(system=c.URI_SYSTEM, value=f"urn:uuid:{checkup.id}")],
        status="final",
        code=fixator_concept(c.CHECKUP),
        subject=patient,
        focus=[care_plan],
        effectiveDateTime=None if checkup.date is None else fhir_date(checkup.date),
        issued=fhir_instant(checkup.created_at),
        component=parts,
        note=[Annotation(text=cause) for cause in checkup.likely_causes] or None,
    )
