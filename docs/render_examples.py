"""Render the documentation's example prescriptions: ``docs/<name>-prescription.{html,pdf,png}``.

    .venv/bin/python docs/render_examples.py

Two plans, each computed by the service's own code end to end, in memory (a throwaway SQLite
database, ``POST /v1/plans``, then ``GET /v1/plans/{id}/schedule`` as ``text/html`` and
``application/pdf``):

- ``tibia``: a right tibia described in clinical terms (170 mm rings, mounting case 1, 10 deg
  varus, 15 mm short, bone diameter 28 mm), day 1 seven days after surgery, a check-up every
  7 days, with its clinic block; the generic strut catalogue and the default limits.
- ``example2``: the paper's Example 2 (mounting case 2) in 10 adjustments, two a day from
  2027-01-04, with the rate limit and the bone-contact check overridden (under the default
  limits it does not plan): every page carries the red override box.

Page 1 of each PDF becomes the PNG (needs poppler's ``pdftoppm``; without it the PNGs are left
as they were). Plan ids and times differ on each run. The throwaway app runs in development
mode with ``GSFIXATOR_AUTH=off``: it listens on no socket, so no API key is needed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from service.app import create_app
from service.db import migrate
from service.examples import clinic_tibia_request, paper_example_request
from service.settings import Settings

DOCS = Path(__file__).resolve().parent

TIBIA: dict[str, Any] = clinic_tibia_request(
    patient_ref="EXAMPLE-TIBIA",
    clinic={
        "name": "Limb Reconstruction Unit",
        "phone": "0100 000 0000",
        "surgeon": "the operating surgeon",
    },
)

EXAMPLE_2 = paper_example_request(
    2,
    patient_ref="EXAMPLE-2 (paper, Section 2.2)",
    correction={
        "start_date": "2027-01-04",
        "adjustments_per_day": 2,
        "steps": 10,
        "overrides": ["rate_limit", "bone_contact"],
    },
)

EXAMPLES: dict[str, dict[str, Any]] = {"tibia": TIBIA, "example2": EXAMPLE_2}


def main() -> int:
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch)
        url = f"sqlite+pysqlite:///{directory / 'examples.sqlite3'}"
        migrate.upgrade(url)
        # In-process only; an unknown variable is ignored where the setting does not exist.
        os.environ.update({"GSFIXATOR_ENV": "development", "GSFIXATOR_AUTH": "off"})
        settings = Settings(database_url=url, data_dir=directory)
        rendered: dict[str, tuple[str, bytes]] = {}
        with TestClient(create_app(settings)) as client:
            for name, request in EXAMPLES.items():
                created = client.post("/v1/plans", json=request)
                if created.status_code != 201:
                    print(f"{name}: {created.status_code} {created.text}", file=sys.stderr)
                    return 1
                schedule = f"/v1/plans/{created.json()['id']}/schedule"
                html = client.get(schedule, headers={"Accept": "text/html"})
                pdf = client.get(schedule, headers={"Accept": "application/pdf"})
                html.raise_for_status()
                pdf.raise_for_status()
                rendered[name] = (html.text, pdf.content)
    pdftoppm = shutil.which("pdftoppm")
    for name, (html_text, pdf_bytes) in rendered.items():
        stem = DOCS / f"{name}-prescription"
        stem.with_suffix(".html").write_text(html_text, encoding="utf-8")
        stem.with_suffix(".pdf").write_bytes(pdf_bytes)
        if pdftoppm is None:
            print(f"pdftoppm not found: {stem.name}.png not updated", file=sys.stderr)
            continue
        subprocess.run(
            [pdftoppm, "-png", "-r", "100", "-f", "1", "-l", "1", "-singlefile"]
            + [str(stem.with_suffix(".pdf")), str(stem)],
            check=True,
        )
        print(f"wrote docs/{stem.name}.html, .pdf and .png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
