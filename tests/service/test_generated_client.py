"""A Python client generated from the served ``/openapi.json`` by openapi-python-client, used as
generated (no edits), against ``gsfixator serve`` on a free port: it creates a plan, reads it,
lists the patient's plans, revises the plan and downloads the prescription PDF, all with one
integration key (which reads what it made)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from service.schemas import plan_request
from tests.service import procs

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PACKAGE = "gsfixator_client"


@pytest.fixture(scope="module")
def server(
    database_url: str, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[procs.ServiceProcess]:
    directory = tmp_path_factory.mktemp("client-server")
    with procs.ServiceProcess(database_url, log_path=directory / "serve.log") as service:
        yield service


def generate(server: procs.ServiceProcess, directory: Path) -> Path:
    """The client generated from the server's /openapi.json, in ``directory``."""
    spec = server.request("GET", "/openapi.json")
    assert spec.status == 200
    (directory / "schema.json").write_bytes(spec.body)
    bin_dir = Path(sys.executable).parent
    done = subprocess.run(
        [
            str(bin_dir / "openapi-python-client"),
            "generate",
            "--path",
            "schema.json",
            "--output-path",
            "client",
        ],
        cwd=directory,
        env={**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"},
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    # every operation was generated: nothing skipped as unsupported
    assert "Warning" not in done.stdout + done.stderr, done.stdout + done.stderr
    return directory / "client"


@pytest.fixture
def client_package(server: procs.ServiceProcess, tmp_path: Path) -> Iterator[ModuleType]:
    root = generate(server, tmp_path)
    sys.path.insert(0, str(root))
    try:
        import gsfixator_client  # type: ignore[import-not-found]

        yield gsfixator_client
    finally:
        sys.path.remove(str(root))
        for name in [n for n in sys.modules if n == PACKAGE or n.startswith(PACKAGE + ".")]:
            del sys.modules[name]


def body(name: str, patient_ref: str) -> dict[str, Any]:
    document: dict[str, Any] = json.loads((EXAMPLES / name).read_text())
    document["patient_ref"] = patient_ref
    return document


def request_body(package: ModuleType, document: dict[str, Any]) -> Any:
    """``document`` as the generated model of its variant of the plan request (the schema's
    union: one model per mounting case and form, named as the service's variant)."""
    variant = type(plan_request(document)).__name__
    model = getattr(package.models, variant)
    assert isinstance(model, type)
    parsed = model.from_dict(document)
    assert parsed.to_dict() == document  # the generated model keeps every field it was given
    return parsed


def test_a_generated_client_plans_reads_lists_revises_and_downloads_the_pdf(
    server: procs.ServiceProcess, client_package: ModuleType, tmp_path: Path
) -> None:
    from gsfixator_client.api.plans import (  # type: ignore[import-not-found]
        create_plan,
        create_revision,
        get_plan,
        get_schedule,
        get_schedule_pdf,
        list_plans,
    )
    from gsfixator_client.models import (  # type: ignore[import-not-found]
        GetScheduleFormatType0,
        Plan,
        PlanPage,
    )

    key = procs.create_key(server.database_url, "integration", cwd=tmp_path, name="generated")
    client = client_package.AuthenticatedClient(
        base_url=f"http://{procs.LOOPBACK}:{server.port}", token=key, timeout=60.0
    )
    patient_ref = f"MRN-{uuid.uuid4().hex[:10]}"
    with client as api:
        created = create_plan.sync_detailed(
            client=api,
            body=request_body(client_package, body("plan-right-tibia.json", patient_ref)),
        )
        assert created.status_code == 201, created.content
        plan = created.parsed
        assert isinstance(plan, Plan) and plan.revision == 1

        read = get_plan.sync(plan.id, client=api)
        assert isinstance(read, Plan) and read.id == plan.id

        page = list_plans.sync(client=api, patient_ref=patient_ref)
        assert isinstance(page, PlanPage)
        assert [item.id for item in page.items] == [plan.id]

        revised = create_revision.sync_detailed(
            plan.id,
            client=api,
            body=request_body(client_package, body("revision-after-checkup.json", patient_ref)),
        )
        assert revised.status_code == 201, revised.content
        revision = revised.parsed
        assert isinstance(revision, Plan)
        assert (revision.parent_id, revision.revision) == (plan.id, 2)
        page = list_plans.sync(client=api, patient_ref=patient_ref)
        assert [item.id for item in page.items] == [revision.id, plan.id]

        schedule = get_schedule.sync(plan.id, client=api, format_=GetScheduleFormatType0.JSON)
        assert schedule is not None and schedule.plan_id == plan.id
        # The PDF's own operation gives a File (its bytes), the generated code as it is.
        pdf = get_schedule_pdf.sync(revision.id, client=api)
        assert pdf is not None
        assert pdf.payload.read().startswith(b"%PDF")
