"""Render the paper's Example 2 as a clinician gets it: ``docs/example2-prescription.*``.

    .venv/bin/python docs/render_example2.py

Runs the service's own code end to end, in memory: a throwaway SQLite database, ``POST
/v1/plans`` with Example 2 (mounting case 2; the generic strut catalogue, one adjustment a
day from 2027-01-04, the default 1 mm/day limit), then ``GET /v1/plans/{id}/schedule`` as
``text/html`` and ``application/pdf``. Page 1 of the PDF becomes the PNG (needs poppler's
``pdftoppm``; without it the PNG is left as it was). The plan id and time differ on each run.
The throwaway app runs in development mode with ``GSFIXATOR_AUTH=off``: it listens on no
socket, so no API key is needed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from fastapi.testclient import TestClient

from service.app import create_app
from service.db import migrate
from service.examples import paper_example_request
from service.settings import Settings

DOCS = Path(__file__).resolve().parent

EXAMPLE_2 = paper_example_request(
    2,
    patient_ref="EXAMPLE-2 (paper, Section 2.2)",
    correction={"start_date": "2027-01-04", "adjustments_per_day": 1},
)


def main() -> int:
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch)
        url = f"sqlite+pysqlite:///{directory / 'example2.sqlite3'}"
        migrate.upgrade(url)
        # In-process only; an unknown variable is ignored where the setting does not exist.
        os.environ.update({"GSFIXATOR_ENV": "development", "GSFIXATOR_AUTH": "off"})
        settings = Settings(database_url=url, data_dir=directory)
        with TestClient(create_app(settings)) as client:
            created = client.post("/v1/plans", json=EXAMPLE_2)
            created.raise_for_status()
            schedule = f"/v1/plans/{created.json()['id']}/schedule"
            html = client.get(schedule, headers={"Accept": "text/html"})
            pdf = client.get(schedule, headers={"Accept": "application/pdf"})
            html.raise_for_status()
            pdf.raise_for_status()
        (DOCS / "example2-prescription.html").write_text(html.text, encoding="utf-8")
        (DOCS / "example2-prescription.pdf").write_bytes(pdf.content)
        pdftoppm = shutil.which("pdftoppm")
        if pdftoppm is None:
            print("pdftoppm not found: docs/example2-prescription.png not updated", file=sys.stderr)
            return 0
        subprocess.run(
            [
                pdftoppm,
                "-png",
                "-r",
                "100",
                "-f",
                "1",
                "-l",
                "1",
                "-singlefile",
                str(DOCS / "example2-prescription.pdf"),
                str(DOCS / "example2-prescription"),
            ],
            check=True,
        )
    print("wrote docs/example2-prescription.html, .pdf and .png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
