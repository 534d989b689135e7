"""Fuzzing: schemathesis against the app's own OpenAPI schema, every operation.

Runs in-process (ASGI) on the migrated database of this pass, with keys required and the real
planner. Each operation gets a key of a role it admits (its ``x-roles``; none for ``/livez`` and
``/readyz``), so requests get past authentication into validation, planning, storage and
rendering; schemathesis's ``ignored_auth`` check sends each authorised request again without
the key and with a wrong one, and expects a refusal.

Schema-valid but random values rarely describe a fracture the model can correct, so some
positive cases are aimed (deterministically, from the generated values):

* half of the ``plan_id`` values become the id of a plan stored before the run, so the read,
  the schedule and revisions of a real plan are fuzzed, not only their 404; half of the
  ``key_id`` values become a stored key, half of the ``radiograph_id`` and ``set_id`` values a
  stored radiograph and landmark set;
* half of the bodies measuring or storing landmarks become the drawn limb's landmarks
  (tests/core/test_landmarks.py) with one generated part, stored ones on the stored AP and
  lateral radiographs;
* a schedule request asks for a media type from :data:`ACCEPT` (every format, quality values,
  wildcards, ranges matching nothing, malformed ones);
* half of the bodies of plans, revisions and kinematics become near-valid: the paper's
  Example 1 (for a revision, its check-up X-ray, Example 2; for the forward kinematics,
  Example 1's mounting lengths) in 10 steps with the overrides the paper's 100 mm rings need
  (``PAPER_CORRECTION``: under the default checks no pace plans them), with generated parts
  swapped in (one correction option, one measurement, the initial guess and assembly-mode
  flag); a third of the revisions keep Example 2 as measured, and half of the near-valid ones
  name no check-up (none is stored).

Generation is derandomised (fixed seed): the same examples run every time. Checks: no 5xx, every
status documented, bodies and headers matching the schema, documented content types, schema-
invalid input refused with a 4xx, a schema-valid plan request planned and a schema-valid
inverse kinematics request answered (unless refused for one of the refusals
:data:`ACCEPTED_BODIES` names with their reasons, what only the planning, the geometry of values
together or the stored data can tell), and the key enforced. ``GSFIXATOR_MAX_STEPS`` is 60
here, so a schema-valid request for thousands of steps is a quick 422 instead of seconds of
planning.
"""

from __future__ import annotations

import json
import zlib
from collections import Counter, defaultdict
from collections.abc import Iterator
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.generation.case import Case
from schemathesis.python import asgi
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    ignored_auth,
    negative_data_rejection,
    positive_data_acceptance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)
from starlette.types import ASGIApp

from service.app import create_app
from service.audit import service as audit
from service.db.engine import Database
from service.examples import paper_example_request
from service.keys import service as keys
from service.settings import Settings
from tests.service.fakes import example_request
from tests.service.radiographs.test_radiographs_api import measure_body, png_bytes

#: The image stored before the run (its reads and its image are fuzzed on it).
RADIOGRAPH_PNG = png_bytes(64, 48)

#: Examples per operation in the fuzzing phase (after schemathesis's examples and coverage).
MAX_EXAMPLES = 200
#: The role used when an operation admits several.
ROLE_PREFERENCE = ("clinician", "integration", "auditor", "admin")
#: Refusals of a schema-valid inverse kinematics request that no JSON schema can say, by problem
#: code: the geometry of several values together.
GEOMETRY_REFUSALS = {
    "impossible_triangle": "ring sides breaking the triangle inequality: a relation of values",
    "axis_tilt": "a fragment axis at 90 deg from its ring, from several angles together",
    "invalid_input": "a ring too small to compute, from several values together",
    "singular_configuration": "a pose at a singularity of the frame's geometry",
    "unreachable_configuration": "a pose in which the rings would pass each other",
    # Not said by the schema yet (the catalogue-ring frame is not a union by hole count):
    "frame_form": "catalogue rings with three holes on one ring and six on the other",
}
#: Refusals of a schema-valid plan request that no JSON schema can say, by problem code: what
#: depends on stored data, on the deployment's settings, or on the geometry of values together.
UNEXPRESSED_REFUSALS = {
    **GEOMETRY_REFUSALS,
    "patient_mismatch": "a revision is for the patient of the stored plan it revises",
    "radiograph_landmarks_not_found": "a landmark set named that is not stored (or another "
    "owner's)",
    "idempotency_key_reused": "an Idempotency-Key the service stored with another body",
    "invalid_input": "a strut size or a ring the deployment's catalogues lack (or its holes); a "
    "ring too small to compute; frame offsets that put the ring below the osteotomy; steps and "
    "days both given",
    "too_many_steps": "GSFIXATOR_MAX_STEPS is the deployment's (60 here), not the schema's",
    "date_out_of_range": "a start date whose schedule would run past 9999-12-31",
    "unreachable_lengths": "strut readings (frame_state) that no pose of the frame satisfies",
    "correction_crosses_singularity": "mounting and target on both sides of a singularity",
    "strut_out_of_range": "a strut length beyond every size of the catalogue",
    "rate_limit_exceeded": "n steps too few for the speed limits of the points of interest",
    "bone_contact": "bone ends that meet on the way: the geometry of the whole path",
    "strut_collision": "struts that meet on the way: the geometry of the whole path",
    "joint_angle_exceeded": "a joint bent past its range on the way",
    "measurement_mismatch": "measurements contradicting each other beyond measuring error",
    "mounting_mismatch": "strut readings and radiographs describing different mountings",
    "revision_mismatch": "a revision that does not describe the frame its parent left",
}
#: The operations whose schema-valid bodies the service must accept, each but for the refusals
#: named (with their reasons) that no schema can say.
ACCEPTED_BODIES: dict[str, dict[str, str]] = {
    "POST /v1/plans": UNEXPRESSED_REFUSALS,
    "POST /v1/plans/{plan_id}/revisions": UNEXPRESSED_REFUSALS,
    "POST /v1/kinematics/inverse": GEOMETRY_REFUSALS,
}
#: How often each of them refused a positive plan request (printed at the end).
REFUSED: Counter[str] = Counter()


def _refusal_codes(response: Any) -> set[str]:
    """The problem codes of a refusal: its own, or each field's of a validation problem."""
    try:
        body = response.json()
    except ValueError:
        return set()
    if not isinstance(body, dict):
        return set()
    if body.get("code") == "validation":
        return {str(error.get("code")) for error in body.get("errors") or [{}]}
    return {str(body.get("code"))}


@schemathesis.check
def plan_request_accepted(ctx: Any, response: Any, case: Case[Any]) -> bool | None:
    """schemathesis's ``positive_data_acceptance`` on the plan requests: a schema-valid plan
    request is planned, unless refused for what only the planning can tell
    (:data:`UNEXPRESSED_REFUSALS`)."""
    refusals = ACCEPTED_BODIES.get(case.operation.label)
    if refusals is None:
        return None
    codes = _refusal_codes(response)
    if response.status_code == 422 and codes and codes <= set(refusals):
        REFUSED.update(codes)
        return None
    return positive_data_acceptance(ctx, response, case)


CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
    response_headers_conformance,
    negative_data_rejection,
    plan_request_accepted,
    ignored_auth,
]
#: Operations that cannot answer 2xx to any request: an upload of generated bytes (never an
#: image; schemathesis counts a real image sent in its place as a schema-violating body
#: accepted). Storing real images: tests/service/radiographs/test_radiographs_api.py.
NEVER_SUCCEED: frozenset[str] = frozenset({"POST /v1/radiographs"})
#: Statuses answered, by operation (printed at the end, and checked for reach).
STATUSES: defaultdict[str, Counter[int]] = defaultdict(Counter)
PATIENT = "MRN-fuzz"


class Fuzzed:
    """A key per role, a stored plan (of :data:`PATIENT`, Example 1) and a stored key."""

    def __init__(
        self,
        role_keys: dict[str, str],
        plan: dict[str, Any],
        key_id: str,
        radiographs: dict[str, str],
        landmark_set_id: str,
    ) -> None:
        self.role_keys = role_keys
        #: A stored AP and lateral radiograph (small PNGs) of :data:`PATIENT`, by view.
        self.radiographs = radiographs
        self.radiograph_id = radiographs["ap"]
        #: A landmark set stored on them.
        self.landmark_set_id = landmark_set_id
        self.plan_id = str(plan["id"])
        self.initial_lengths_mm = list(plan["initial_strut_lengths_mm"])
        #: What a check-up on the plan's first adjustment day finds when all went to plan.
        first = plan["steps"][1]
        self.checkup = {"day": first["day"], "strut_readings_mm": first["strut_readings_mm"]}
        self.key_id = key_id

    def headers(self, operation: Any) -> dict[str, str]:
        roles = operation.definition.raw.get("x-roles")
        if roles is None:  # public: /livez, /readyz
            return {}
        preferred = [role for role in ROLE_PREFERENCE if role in roles] or ["integration"]
        return {"Authorization": f"Bearer {self.role_keys[preferred[0]]}"}


class Forward:
    """The ASGI app schemathesis calls (its checks too): the ``fuzzed`` fixture's app, which
    needs the database of this pass and so cannot be built at collection."""

    target: ASGIApp | None = None

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if self.target is None:
            raise RuntimeError("the app under test is built by the `fuzzed` fixture")
        await self.target(scope, receive, send)


FORWARD = Forward()


def _schema_document() -> dict[str, Any]:
    """The app's OpenAPI document (building an app connects to nothing: no database here)."""
    return create_app(Settings(database_url="sqlite:///unused.sqlite3", auth="on")).openapi()


#: Loaded at collection so that each operation is a test of its own.
schema = schemathesis.openapi.from_dict(_schema_document())
schema.app = FORWARD
# Unknown query parameters are ignored, as HTTP APIs do (the schema does not forbid them); the
# key is ours (``Fuzzed.headers``), not generated, so the Authorization header is not mutated.
schema.config.generation.update(allow_extra_parameters=False, with_security_parameters=False)


@pytest.fixture(scope="module")
def fuzzed(database_url: str) -> Iterator[Fuzzed]:
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            origin = audit.Origin.of_command({"command": "test_fuzz"})
            role_keys = {
                role: keys.create(session, role=role, name=f"fuzz {role}", origin=origin).text
                for role in ("integration", "clinician", "auditor", "admin")
            }
            spare = keys.create(session, role="integration", name="fuzz spare", origin=origin)
    finally:
        database.dispose()
    # The fuzzer sends thousands of bad keys from one address, and thousands of plan requests
    # with one key within a minute: the per-address limit of refused keys and the per-key
    # limit of plans (both tested in tests/service/trust/test_limits.py) are lifted here, or
    # every later request, good ones too, would be a 429 (the faster plans are computed, the
    # sooner the fuzzer would reach the plans' limit).
    FORWARD.target = create_app(
        Settings(
            database_url=database_url,
            auth="on",
            max_steps=60,
            auth_failures_per_minute=10_000,
            plans_per_minute=10_000_000,
        )
    )
    STATUSES.clear()
    REFUSED.clear()
    try:
        with asgi.get_client(FORWARD) as client:  # starts the app's lifespan (kept for the module)
            created = client.post(
                "/v1/plans",
                data=json.dumps(example_request(patient_ref=PATIENT)),
                headers={
                    "Content-Type": "application/json",
                    "Authorization": f"Bearer {role_keys['integration']}",
                },
            )
            assert created.status_code == 201, created.text
            radiographs = {}
            for view in ("ap", "lateral"):
                radiograph = client.post(
                    "/v1/radiographs",
                    params={"view": view, "patient_ref": PATIENT},
                    data=RADIOGRAPH_PNG,
                    headers={
                        "Content-Type": "image/png",
                        "Authorization": f"Bearer {role_keys['integration']}",
                    },
                )
                assert radiograph.status_code == 201, radiograph.text
                radiographs[view] = radiograph.json()["id"]
            landmark_set = client.post(
                "/v1/radiographs/landmarks",
                data=json.dumps(_placed_landmarks(measure_body(), radiographs)),
                headers={
                    "Content-Type": "application/json",
                    "Authorization": f"Bearer {role_keys['integration']}",
                },
            )
            assert landmark_set.status_code == 201, landmark_set.text
        yield Fuzzed(
            role_keys,
            created.json(),
            spare.record.id,
            radiographs,
            landmark_set.json()["id"],
        )
    finally:
        asgi.shutdown_lifespans()
        FORWARD.target = None
    summary = {label: dict(sorted(counts.items())) for label, counts in sorted(STATUSES.items())}
    print("\nfuzz statuses:", json.dumps(summary, indent=1))
    print("plan requests refused for what the schema cannot say:", dict(REFUSED))
    if len(STATUSES) == len(list(schema.get_all_operations())):  # all ran here (not split by -n)
        unreached = [
            label
            for label, counts in STATUSES.items()
            if label not in NEVER_SUCCEED and not any(200 <= s < 300 for s in counts)
        ]
        assert not unreached, f"no request of these operations succeeded: {unreached}"


def _chosen(value: Any) -> bool:
    """Half of the generated values, always the same half."""
    return zlib.crc32(repr(value).encode()) % 2 == 0


def _positive(case: Case[Any]) -> bool:
    return case.meta is None or not case.meta.generation.mode.is_negative


def _fits_the_body(body: dict[str, Any], name: str, field: str, value: Any) -> bool:
    """Whether ``value`` may go into ``body[name][field]`` and keep the body of its own variant
    (the paper's examples: a mounting case, the deformity measured): the generated body may be
    of another variant, whose values the body's own refuses, and a body made schema-invalid
    that way is no positive case."""
    if name == "measurements":
        if field in body[name]:
            return value is not None  # a measurement the case requires
        return value is None or field == "bone_diameter_mm"  # absent or null, or optional
    if field == "structures_at_risk":  # placed in words only with the clinical deformity
        return not any(isinstance(s, dict) and s.get("position") is not None for s in value or [])
    return True


def _swap_one(body: dict[str, Any], generated: dict[str, Any], name: str) -> None:
    """Put one of the generated ``generated[name]`` fields into ``body[name]``, among those
    that keep the body of its variant (:func:`_fits_the_body`)."""
    fields = generated.get(name)
    if not isinstance(fields, dict):
        return
    fitting = sorted(f for f, value in fields.items() if _fits_the_body(body, name, f, value))
    if fitting:
        chosen = fitting[zlib.crc32(repr(fields).encode()) % len(fitting)]
        body[name][chosen] = fields[chosen]


def _near_valid(path: str, generated: dict[str, Any], fuzzed: Fuzzed) -> dict[str, Any]:
    """A body that plans (Example 1; for a revision, its check-up X-ray, Example 2; for the
    forward kinematics, Example 1's mounting lengths) with generated parts swapped in: one
    correction option, one measurement, the guess and assembly-mode flag."""
    if path.endswith("/checkups"):  # the plan's own readings of a day, one part generated
        checkup = dict(fuzzed.checkup)
        if not generated:
            return checkup
        chosen = sorted(generated)[zlib.crc32(repr(generated).encode()) % len(generated)]
        checkup[chosen] = generated[chosen]
        return checkup
    body = example_request(patient_ref=PATIENT)
    if path.endswith("/revisions"):
        body = paper_example_request(2, patient_ref=PATIENT)
    if path == "/v1/kinematics/forward":
        forward = {"frame": body["frame"], "strut_lengths_mm": fuzzed.initial_lengths_mm}
        for name in ("initial_guess", "all_assembly_modes"):
            if name in generated:
                forward[name] = generated[name]
        return forward
    if path.endswith("/revisions") and zlib.crc32(repr(generated).encode()) % 3 == 0:
        # A third as measured: a check-up X-ray's every measurement is tied to the others, so a
        # generated one in its place is almost always a contradiction the service refuses.
        return body
    _swap_one(body, generated, "measurements")
    if path == "/v1/kinematics/inverse":
        return {name: body[name] for name in ("frame", "mounting_case", "measurements")}
    _swap_one(body, generated, "correction")
    return body


def _aim_landmark_set(body: dict[str, Any], fuzzed: Fuzzed) -> None:
    """A plan request naming a landmark set: a third kept as generated (refused, no such set),
    a third naming the stored set (its patient's), a third naming none, so that the planning
    is still reached."""
    choice = zlib.crc32(repr(body["radiograph_landmarks_id"]).encode()) % 3
    if choice == 1:
        body.update(radiograph_landmarks_id=fuzzed.landmark_set_id, patient_ref=PATIENT)
    elif choice == 2:
        del body["radiograph_landmarks_id"]


def _placed_landmarks(body: dict[str, Any], radiographs: dict[str, str]) -> dict[str, Any]:
    """``body``'s landmarks placed on the stored radiographs (each view naming its own)."""
    for view, radiograph_id in radiographs.items():
        if isinstance(body.get(view), dict):
            body[view] = {**body[view], "radiograph_id": radiograph_id}
    return body


def _near_valid_landmarks(generated: dict[str, Any]) -> dict[str, Any]:
    """The drawn limb's landmarks (tests/core/test_landmarks.py) with one generated part
    swapped in (the side, the bone, the rotation or one view)."""
    body = measure_body()
    chosen = sorted(generated)[zlib.crc32(repr(generated).encode()) % len(generated)]
    if chosen in ("side", "bone", "axial_rotation"):
        body[chosen] = generated[chosen]
    return body


#: What a schedule request accepts (chosen from the generated path): every format, quality
#: values, wildcards, ranges that match nothing (406) and malformed ones; ``None``: as generated.
ACCEPT = (
    None,
    "application/json",
    "text/csv",
    "text/html",
    "application/pdf",
    "text/*;q=0.5, application/pdf;q=0.4",
    "*/*;q=0.1, text/html",
    "image/png",
    "text/html;q=0, */*;q=0",
    "application/pdf;q=nonsense, text/csv;q=2",
    ";;, /, text/",
)
#: The operations whose positive bodies are sometimes made near-valid.
NEAR_VALID = {
    "/v1/plans",
    "/v1/plans/{plan_id}/revisions",
    "/v1/plans/{plan_id}/checkups",
    "/v1/kinematics/forward",
    "/v1/kinematics/inverse",
}


def aim(case: Case[Any], fuzzed: Fuzzed) -> dict[str, str]:
    """Point some positive cases at stored things and near-valid bodies (see the docstring);
    returns the headers to send besides the key (a schedule's ``Accept``)."""
    if not _positive(case):
        return {}
    path = case.path_parameters or {}
    generated = repr(path)
    for name, stored in (
        ("plan_id", fuzzed.plan_id),
        ("key_id", fuzzed.key_id),
        ("radiograph_id", fuzzed.radiograph_id),
        ("set_id", fuzzed.landmark_set_id),
    ):
        if name in path and _chosen(path[name]):
            path[name] = stored
    if case.operation.path in NEAR_VALID and isinstance(case.body, dict) and _chosen(case.body):
        case.body = _near_valid(case.operation.path, case.body, fuzzed)
        if case.query and "checkup_id" in case.query and _chosen(case.query):
            # No check-up is stored: a revision from one named is a 404 (tested in
            # tests/service/plans/test_checkups.py), and the body would not be reached.
            del case.query["checkup_id"]
    if isinstance(case.body, dict) and "radiograph_landmarks_id" in case.body:
        _aim_landmark_set(case.body, fuzzed)
    if case.operation.path == "/v1/radiographs/measure" and isinstance(case.body, dict):
        if _chosen(case.body):
            case.body = _near_valid_landmarks(case.body)
    if case.operation.path == "/v1/radiographs/landmarks" and isinstance(case.body, dict):
        if _chosen(case.body):  # stored on the fixture's radiographs
            case.body = _placed_landmarks(_near_valid_landmarks(case.body), fuzzed.radiographs)
    if case.operation.path == "/v1/plans/{plan_id}/schedule":
        accept = ACCEPT[zlib.crc32(generated.encode()) % len(ACCEPT)]
        if accept is not None:
            return {"Accept": accept}
    return {}


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
def test_every_operation_conforms_to_its_schema(case: Case[Any], fuzzed: Fuzzed) -> None:
    headers = {**fuzzed.headers(case.operation), **aim(case, fuzzed)}
    response = case.call_and_validate(headers=headers, checks=CHECKS)
    STATUSES[case.operation.label][response.status_code] += 1
