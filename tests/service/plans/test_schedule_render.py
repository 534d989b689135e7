"""``GET /v1/plans/{id}/schedule``: the prescription as JSON, CSV, printable HTML and PDF.

The plan is the paper's Example 2 (mounting case 2) computed by the real planner in 10
adjustments with the rate limit and the bone-contact check overridden (the paper's examples do
not plan under the default limits), with a two-size strut catalogue that forces strut changes,
two adjustments a day and a start date. A right-tibia case in clinical terms (latency, check-ups,
a clinic) shows the patient's sheet without overrides.

The HTML page is printed by a real headless Chromium and read back with poppler's pdftotext;
the PDF (fpdf2) is read back with pdftotext and rasterised with pdftoppm. Those
tests skip, with the reason, where Chromium or poppler is missing, and fail when ``CI=true``.
"""

from __future__ import annotations

import csv
import datetime
import datetime as dt
import io
import json
import os
import re
import shutil
import subprocess
import uuid
import zlib
from collections.abc import Callable, Sequence
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.examples import clinic_tibia_request, paper_example_request, safe_request
from service.problems import PROBLEM_JSON
from service.render.csv import HEADER
from service.render.html import render_html
from service.render.pdf import render_pdf
from service.render.view import fmt_fixed
from service.schemas import Plan
from service.settings import Settings
from tests.service.fakes import example_request

#: Sizes that force a change on Example 2: strut 3 goes from 208.2 mm to 175.8 mm.
TWO_SIZES = {
    "name": "two-size test catalogue",
    "about": "forces strut changes on the paper's Example 2",
    "sizes": [
        {
            "name": "short",
            "min_length_mm": 150.0,
            "max_length_mm": 195.0,
            "reading_offset_mm": 140.0,
            "graduation_mm": 0.5,
            "colour": "#2b6cb0",
        },
        {
            "name": "long",
            "min_length_mm": 190.0,
            "max_length_mm": 260.0,
            "reading_offset_mm": 180.0,
            "graduation_mm": 0.5,
            "colour": "#d69e2e",
        },
    ],
}

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-pdf-header-footer",
)


OVERRIDES = ["rate_limit", "bone_contact"]
OVERRIDE_LINES = (
    "Rate limit overridden by the surgeon",
    "Bone contact check overridden by the surgeon",
)
MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")
COLOURS = ("red", "orange", "yellow", "green", "blue", "violet")


def example2_request(patient_ref: str, **correction: Any) -> dict[str, Any]:
    """The paper's Example 2 (Section 2.2, case 2) with a clinical calendar, in 10 adjustments
    with the rate limit and the bone-contact check overridden."""
    return paper_example_request(
        2,
        patient_ref=patient_ref,
        correction={
            "start_date": "2027-01-04",
            "adjustments_per_day": 2,
            "steps": 10,
            "overrides": OVERRIDES,
            **correction,
        },
    )


def tibia_request(patient_ref: str, **changes: Any) -> dict[str, Any]:
    """A right tibia in clinical terms: 170 mm rings, 10 deg varus, 15 mm short."""
    return clinic_tibia_request(patient_ref=patient_ref, **changes)


def plain_date(iso: str) -> str:
    """``2027-01-04`` as the patient's sheet prints it: ``Mon 4 Jan 2027``."""
    date = datetime.date.fromisoformat(iso)
    day = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")[date.weekday()]
    return f"{day} {date.day} {MONTHS[date.month - 1]} {date.year}"


def ordinal(n: int) -> str:
    return {1: "1st", 2: "2nd", 3: "3rd"}.get(n, f"{n}th")


@pytest.fixture(scope="module")
def two_sizes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A strut catalogue file that forces strut changes on Example 2."""
    path = tmp_path_factory.mktemp("catalogue") / "two_sizes.json"
    path.write_text(json.dumps(TWO_SIZES))
    return path


_EXAMPLE2: dict[str, dict[str, Any]] = {}
_TIBIA: dict[str, dict[str, Any]] = {}


@pytest.fixture
def tibia(
    make_client: Callable[..., TestClient], settings: Settings
) -> tuple[TestClient, dict[str, Any]]:
    """A client with the real planner and the generic catalogue, and the tibial case's plan."""
    client = make_client(settings, real=True)
    if settings.database_url not in _TIBIA:
        created = client.post("/v1/plans", json=tibia_request(f"MRN-{uuid.uuid4().hex[:10]}"))
        assert created.status_code == 201, created.text
        _TIBIA[settings.database_url] = created.json()
    return client, _TIBIA[settings.database_url]


@pytest.fixture
def example2(
    make_client: Callable[..., TestClient], settings: Settings, two_sizes: Path
) -> tuple[TestClient, dict[str, Any]]:
    """A client with the real planner and the two-size catalogue, and Example 2's stored plan
    (computed by the first test that asks; the database is shared by the session)."""
    client = make_client(settings.model_copy(update={"strut_catalogue": two_sizes}), real=True)
    if settings.database_url not in _EXAMPLE2:
        request = example2_request(f"MRN-{uuid.uuid4().hex[:10]}")
        created = client.post("/v1/plans", json=request)
        assert created.status_code == 201, created.text
        _EXAMPLE2[settings.database_url] = created.json()
    return client, _EXAMPLE2[settings.database_url]


def reading(value: float) -> str:
    """A 0.5 mm graduation prints one decimal."""
    return f"{value:.1f}"


def row_tokens(step: dict[str, Any]) -> list[str]:
    """What a printed adjustment row must show, in order: number, the date in words, day, the
    adjustment of the day (1st, 2nd), readings."""
    return [
        str(step["step"]),
        *plain_date(step["date"]).split(),
        str(step["day"]),
        ordinal(step["slot"]),
        *(reading(v) for v in step["strut_readings_mm"]),
    ]


def line_tokens(text: str) -> list[list[str]]:
    """Each line's words, a near-range asterisk taken off its reading."""
    return [[word.rstrip("*") for word in split_words(line)] for line in text.splitlines()]


def split_words(line: str) -> list[str]:
    """A printed line's words, an asterisk ending the word it follows (``126.5*+0.5`` is
    ``126.5*`` and ``+0.5``)."""
    return re.findall(r"[^\s*]+\*?|\*", line)


def is_subsequence(wanted: Sequence[str], tokens: Sequence[str]) -> bool:
    it = iter(tokens)
    return all(any(token == w for token in it) for w in wanted)


def assert_every_row_and_change(text: str, plan: dict[str, Any]) -> None:
    """Every adjustment row on one line, the mounting row, and each strut change twice (the
    list and the row of its adjustment, just before that row)."""
    lines = line_tokens(text)
    mounting = [reading(v) for v in plan["steps"][0]["strut_readings_mm"]]
    label = "Read" if plan.get("step_0_from_readings") else "Check"
    assert any(label in line and is_subsequence(mounting, line) for line in lines), "no step 0 row"
    for step in plan["steps"][1:]:
        wanted = row_tokens(step)
        assert any(line[:1] == wanted[:1] and is_subsequence(wanted, line) for line in lines), (
            f"adjustment {step['step']} is not printed as one row: {wanted}"
        )
    flat = " ".join(text.split())
    sheet, report = flat.split("Clinician's report", 1)
    for change in plan["strut_changes"]:
        # The clinician's report lists the instruction as planned; the patient's sheet says it
        # in words (strut number, its clip colour, the sizes by name) just above its row.
        instruction = " ".join(change["instruction"].split())
        assert instruction in report, instruction
        marker = f"Strut change before adjustment {change['step']}:"
        assert sheet.count(marker) == 1, marker
        after = sheet[sheet.index(marker) :]
        step = plan["steps"][change["step"]]
        strut = (
            rf"strut {change['strut']} "
            rf"\({COLOURS[change['strut'] - 1]}, size {change['from_size']}\)"
        )
        set_to = rf"{reading(change['set_reading_mm'])} mm"
        if plan["request"]["correction"].get("patient_changes_struts"):
            words = (
                rf"On day {change['day']}, {plain_date(change['date'])}, [^:]*: set a new "
                rf"size {change['to_size']} strut to {set_to} on its scale, then take out "
                rf"{strut}.{{0,120}}?Change one strut at a time\. "
            )
        else:  # the clinic changes struts, at a visit
            words = (
                rf"At your clinic visit on day {change['day']}, {plain_date(change['date'])}, "
                rf"[^:]*: the clinic changes {strut} for a new size {change['to_size']} strut "
                rf"set to {set_to}\. Do not change struts yourself: come to the clinic\. "
            )
        assert re.search(
            rf"^{re.escape(marker)} {words}"
            rf"(?:Patient .{{0,200}}?Done )?{change['step']} {plain_date(step['date'])} ",
            after,
        ), f"the change before adjustment {change['step']} is not just above its row"
    assert not re.search(r"#[0-9a-fA-F]{6}\b", sheet), "a hex colour on the patient's sheet"
    for symbol in ("e_x", "KG1", "Gxyz", "Slot", "G1'"):
        assert symbol not in sheet, f"{symbol} on the patient's sheet"
    for symbol in ("beta_AP", "e_x", "Gxyz", "Fracture opening"):
        assert symbol in report, f"{symbol} not in the clinician's report"


def assert_overrides_on_every_page(pages: Sequence[str]) -> None:
    for number, text in enumerate(pages, 1):
        flat = " ".join(text.split())
        assert "OVERRIDDEN BY THE SURGEON" in flat, f"no override box on page {number}"
        for line in OVERRIDE_LINES:
            assert line in flat, f"{line!r} not on page {number}"


def assert_strut_colours_by_number(pages: Sequence[str]) -> None:
    """The 'your struts' list names each strut's clip colour; every page of the table names
    them in its column heads."""
    flat = " ".join(" ".join(pages).split())
    for k, colour in enumerate(COLOURS, 1):
        assert re.search(rf"Strut {k} {colour} size \w+", flat), f"strut {k} is not {colour}"
    table_pages = [t for t in pages if re.search(r"^\s*\d+\s+\w{3} \d+ \w{3} \d{4}", t, re.M)]
    assert table_pages
    for text in table_pages:
        heads = " ".join(text.split())
        assert "Strut 1" in heads and "Strut 6" in heads, "column heads not repeated"
        assert is_subsequence(COLOURS, heads.split()), "clip colours not in the heads"


def tools_or_skip(*names: str) -> dict[str, str]:
    found = {name: shutil.which(name) for name in names}
    missing = sorted(name for name, path in found.items() if path is None)
    if missing:
        reason = (
            f"{', '.join(missing)} not installed (Debian: apt-get install chromium poppler-utils)"
        )
        if os.environ.get("CI") == "true":
            pytest.fail(reason)
        pytest.skip(reason)
    return {name: str(path) for name, path in found.items()}


def run(command: Sequence[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(list(command), capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, (command, done.stderr[-2000:])
    return done


def pdf_pages(tools: dict[str, str], path: Path, *, layout: bool = True) -> list[str]:
    info = run([tools["pdfinfo"], str(path)]).stdout
    assert re.search(r"Page size:\s+59[45](\.\d+)? x 84[12](\.\d+)? pts \(A4\)", info), info
    pages = int(re.search(r"Pages:\s+(\d+)", info).group(1))  # type: ignore[union-attr]
    return [
        run(
            [tools["pdftotext"], *(["-layout"] if layout else []), "-f", str(n), "-l", str(n)]
            + [str(path), "-"]
        ).stdout
        for n in range(1, pages + 1)
    ]


def print_with_chromium(tools: dict[str, str], page: str, directory: Path) -> list[str]:
    """The page printed by headless Chromium, as pdftotext reads each page back."""
    source = directory / "prescription.html"
    source.write_text(page, encoding="utf-8")
    printed = directory / "prescription.pdf"
    run(
        [
            tools["chromium"],
            *CHROMIUM_FLAGS,
            f"--user-data-dir={directory / 'profile'}",
            f"--print-to-pdf={printed}",
            source.as_uri(),
        ],
        timeout=180,
    )
    return pdf_pages(tools, printed)


def content_streams(pdf: bytes) -> list[bytes]:
    """Every stream of the PDF, inflated where it is Flate-encoded.

    A stream's bytes are the ``/Length`` its dictionary gives (its data may itself end in a
    carriage return, which a pattern up to ``endstream`` would cut off)."""
    streams = []
    for match in re.finditer(
        rb"<<((?:(?!>>).)*?/Length (\d+)(?:(?!>>).)*?)>>\s*stream\r?\n", pdf, re.S
    ):
        dictionary, length = match.group(1), int(match.group(2))
        data = pdf[match.end() : match.end() + length]
        streams.append(zlib.decompress(data) if b"FlateDecode" in dictionary else data)
    return streams


# --- JSON ---------------------------------------------------------------------------------------


def test_json_has_every_step_with_the_stored_numbers(
    example2: tuple[TestClient, dict[str, Any]],
) -> None:
    client, plan = example2
    response = client.get(f"/v1/plans/{plan['id']}/schedule")
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    assert response.headers["vary"] == "Accept"
    body = response.json()
    assert (body["plan_id"], body["patient_ref"]) == (plan["id"], plan["patient_ref"])
    assert (body["revision"], body["parent_id"]) == (1, None)
    assert body["schedule"] == plan["schedule"]
    assert body["strut_sizes"] == plan["strut_sizes"]
    assert body["strut_changes"] == plan["strut_changes"]
    assert len(plan["strut_changes"]) >= 1 and plan["strut_changes"][0]["strut"] == 3
    assert len(body["steps"]) == len(plan["steps"]) == plan["schedule"]["adjustments"] + 1
    due = {c["step"]: c["instruction"] for c in plan["strut_changes"]}
    for row, step in zip(body["steps"], plan["steps"], strict=True):
        for key in ("step", "day", "date", "slot", "strut_sizes"):
            assert row[key] == step[key], key
        assert row["strut_readings_mm"] == step["strut_readings_mm"]
        assert row["strut_reading_changes_mm"] == step["strut_reading_changes_mm"]
        assert row["strut_change_instructions"] == (
            [due[step["step"]]] if step["step"] in due else []
        )


@pytest.mark.parametrize(
    ("accept", "media_type"),
    [
        (None, "application/json"),
        ("*/*", "application/json"),
        ("application/*", "application/json"),
        ("text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8", "text/html"),
        ("text/*", "text/html"),
        ("application/pdf", "application/pdf"),
        ("application/json;q=0.2, application/pdf;q=0.5, text/csv", "text/csv"),
        ("text/csv;q=0, */*", "application/json"),
    ],
)
def test_accept_picks_the_format(
    example2: tuple[TestClient, dict[str, Any]], accept: str | None, media_type: str
) -> None:
    client, plan = example2
    headers = {} if accept is None else {"Accept": accept}
    response = client.get(f"/v1/plans/{plan['id']}/schedule", headers=headers)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].split(";")[0] == media_type


@pytest.mark.parametrize("accept", ["image/png", "application/json;q=0", "text/plain", "nonsense"])
def test_unacceptable_media_type_is_a_406_problem(
    example2: tuple[TestClient, dict[str, Any]], accept: str
) -> None:
    client, plan = example2
    response = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": accept})
    assert response.status_code == 406
    assert response.headers["content-type"] == PROBLEM_JSON
    body = response.json()
    assert body["status"] == 406 and body["code"] == "not_acceptable"
    assert "text/csv" in body["detail"] and "application/pdf" in body["detail"]


@pytest.mark.parametrize("accept", ["application/json", "text/csv", "text/html", "application/pdf"])
def test_unknown_plan_is_a_404_problem(
    example2: tuple[TestClient, dict[str, Any]], accept: str
) -> None:
    client, _ = example2
    response = client.get(f"/v1/plans/{uuid.uuid4()}/schedule", headers={"Accept": accept})
    assert response.status_code == 404
    assert response.headers["content-type"] == PROBLEM_JSON
    assert response.json()["code"] == "plan_not_found"


def test_openapi_documents_the_four_media_types_and_the_problems(
    example2: tuple[TestClient, dict[str, Any]],
) -> None:
    client, _ = example2
    operation = client.get("/openapi.json").json()["paths"]["/v1/plans/{plan_id}/schedule"]["get"]
    assert operation["summary"]
    content = operation["responses"]["200"]["content"]
    assert set(content) == {"application/json", "text/csv", "text/html", "application/pdf"}
    assert content["application/json"]["schema"]["$ref"].endswith("/PlanSchedule")
    for status in ("404", "406", "422"):
        assert list(operation["responses"][status]["content"]) == [PROBLEM_JSON], status


# --- CSV ----------------------------------------------------------------------------------------


def test_csv_has_a_row_per_step_with_the_stored_numbers(
    example2: tuple[TestClient, dict[str, Any]],
) -> None:
    client, plan = example2
    response = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": "text/csv"})
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/csv")
    assert response.headers["content-disposition"] == (
        f'attachment; filename="plan-{plan["id"]}-schedule.csv"'
    )
    text = response.text
    assert text.endswith("\r\n") and "\n" not in text.replace("\r\n", "")
    rows = list(csv.reader(io.StringIO(text, newline="")))
    assert tuple(rows[0]) == HEADER
    assert all(name.endswith("_mm") for name in rows[0] if "reading" in name or "change_mm" in name)
    assert len(rows) == 1 + len(plan["steps"])
    due = {c["step"]: c["instruction"] for c in plan["strut_changes"]}
    for row, step in zip(rows[1:], plan["steps"], strict=True):
        cells = dict(zip(rows[0], row, strict=True))
        assert int(cells["step"]) == step["step"]
        assert cells["date"] == (step["date"] or "")
        assert (int(cells["day"]), int(cells["slot"])) == (step["day"], step["slot"])
        for k in range(6):
            assert float(cells[f"strut_{k + 1}_reading_mm"]) == step["strut_readings_mm"][k]
            assert float(cells[f"strut_{k + 1}_change_mm"]) == step["strut_reading_changes_mm"][k]
            assert cells[f"strut_{k + 1}_size"] == step["strut_sizes"][k]
        assert cells["strut_change_instructions"] == due.get(step["step"], "")


# --- HTML in Chromium ---------------------------------------------------------------------------


def test_html_printed_by_chromium_shows_every_row_and_change_on_a4(
    example2: tuple[TestClient, dict[str, Any]], tmp_path: Path
) -> None:
    tools = tools_or_skip("chromium", "pdftotext", "pdfinfo")
    client, plan = example2
    response = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": "text/html"})
    assert response.status_code == 200
    assert response.headers["content-type"] == "text/html; charset=utf-8"
    assert "default-src 'none'" in response.headers["content-security-policy"]
    page = response.text
    assert "@page" in page and "size: A4" in page and "<svg" in page
    pages = print_with_chromium(tools, page, tmp_path)
    assert len(pages) >= 2
    for number, text in enumerate(pages, 1):
        assert f"Patient {plan['patient_ref']}" in " ".join(text.split()), (
            f"no running header on page {number}"
        )
        assert f"Page {number} of {len(pages)}" in text
    text = "\n".join(pages)
    assert_every_row_and_change(text, plan)
    assert_overrides_on_every_page(pages)
    assert_strut_colours_by_number(pages)
    assert plan["id"] in text and "Check before day 1" in text
    for words in ("Surgeon's sign-off", "Signature", "Patient's acknowledgement", "Warnings"):
        assert words in text
    # On screen the page has the red box once, and no running-header line.
    assert re.search(r"@media screen \{ table\.schedule th\.running \{ display: none; \} \}", page)


def test_html_escapes_everything(
    make_client: Callable[..., TestClient], settings: Settings, tmp_path: Path
) -> None:
    catalogue = tmp_path / "odd.json"
    odd = json.loads(json.dumps(TWO_SIZES))
    odd["name"] = "<i>cat</i>"
    odd["sizes"][0]["name"] = "<b>short</b>"
    odd["sizes"][1]["colour"] = 'red;background:url("https://x.example/t")'
    catalogue.write_text(json.dumps(odd))
    client = make_client(settings.model_copy(update={"strut_catalogue": catalogue}), real=True)
    patient = "<script>alert(1)</script></style>\"'&"
    created = client.post("/v1/plans", json=example2_request(patient, steps=12))
    assert created.status_code == 201, created.text
    page = client.get(f"/v1/plans/{created.json()['id']}/schedule", headers={"Accept": "text/html"})
    text = page.text
    assert "<script" not in text and "<i>cat" not in text and "<b>short" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;&lt;/style&gt;" in text
    assert text.count("</style>") == 1 and "url(" not in text.split("</style>")[0]
    styles = re.findall(r'style="([^"]*)"', text)
    assert styles and not any("url(" in style or "red" in style for style in styles)
    assert "red;background:url(&#34;https://x.example/t&#34;)" in text  # shown as text only


# --- PDF (fpdf2) --------------------------------------------------------------------------------


def test_pdf_shows_every_row_and_change_with_vector_plots(
    example2: tuple[TestClient, dict[str, Any]], tmp_path: Path
) -> None:
    client, plan = example2
    response = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": "application/pdf"})
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/pdf"
    assert response.headers["content-disposition"].startswith("inline; filename=")
    pdf = response.content
    assert pdf.startswith(b"%PDF-")
    # Vector, not raster: no image XObject (nor inline image), and the pages draw lines.
    assert not re.search(rb"/Subtype\s*/Image", pdf) and b"/XObject" not in pdf
    drawn = b"\n".join(content_streams(pdf))
    assert not re.search(rb"/[^\s/()]+\s+Do\b|\bBI\b", drawn)  # paint an XObject, inline image
    assert re.search(rb"[\d.]+ [\d.]+ l\b", drawn), "no line-to operator"
    assert re.search(rb"\bS\b", drawn), "no stroke operator"
    assert len(re.findall(rb"[\d.]+ [\d.]+ l\b", drawn)) > 4 * len(plan["steps"])

    tools = tools_or_skip("pdftotext", "pdftoppm", "pdfinfo")
    path = tmp_path / "prescription.pdf"
    path.write_bytes(pdf)
    pages = pdf_pages(tools, path)
    for number, text in enumerate(pages, 1):
        assert f"Patient {plan['patient_ref']}" in text, f"no running header on page {number}"
    text = "\n".join(pages)
    assert_every_row_and_change(text, plan)
    assert_overrides_on_every_page(pages)
    assert_strut_colours_by_number(pages)
    assert "Surgeon's sign-off" in text and "Fracture opening" in text

    run(
        [
            tools["pdftoppm"],
            "-png",
            "-r",
            "60",
            "-f",
            "1",
            "-l",
            "1",
            str(path),
            str(tmp_path / "p"),
        ]
    )
    image = next(tmp_path.glob("p-*1.png"))
    assert image.stat().st_size > 10_000
    from PIL import Image  # fpdf2 depends on Pillow

    with Image.open(image) as picture:
        assert picture.size[0] > 400 and picture.size[1] > 600
        colours = picture.convert("RGB").getcolors(maxcolors=1 << 20)
        assert colours is not None and len(colours) > 20, "page 1 is blank"


# --- plans without dates, revisions, warnings ---------------------------------------------------


def test_every_format_renders_a_revision_without_dates(
    client: TestClient, patient_ref: str
) -> None:
    """The fake planner's plans: no start date, a warning, a 3-3 frame; then a revision."""
    first = client.post("/v1/plans", json=example_request(patient_ref=patient_ref))
    assert first.status_code == 201
    revised = client.post(
        f"/v1/plans/{first.json()['id']}/revisions", json=example_request(patient_ref=patient_ref)
    )
    assert revised.status_code == 201
    plan = revised.json()
    url = f"/v1/plans/{plan['id']}/schedule"
    body = client.get(url).json()
    assert (body["revision"], body["parent_id"]) == (2, first.json()["id"])
    assert all(row["date"] is None for row in body["steps"])
    html = client.get(url, headers={"Accept": "text/html"}).text
    assert first.json()["id"] in html and "made by the fake" in html
    assert (
        client.get(url, headers={"Accept": "text/csv"}).text.count("\r\n") == len(plan["steps"]) + 1
    )
    assert client.get(url, headers={"Accept": "application/pdf"}).content.startswith(b"%PDF-")


def test_renderers_take_a_stored_plan_and_keep_unusual_text(
    example2: tuple[TestClient, dict[str, Any]],
) -> None:
    _, plan = example2
    document = Plan.model_validate_json(json.dumps({**plan, "patient_ref": "Żółć-42 \N{SNOWMAN}"}))
    assert "Żółć-42 \N{SNOWMAN}" in render_html(document)
    pdf = render_pdf(document)  # core fonts: characters outside Windows-1252 as [U+XXXX]
    assert pdf.startswith(b"%PDF-")


def test_a_six_six_frame_prints_its_joints(client: TestClient, patient_ref: str) -> None:
    ring = [[80.0, 0.0, 0.0], [40.0, 69.3, 0.0], [-40.0, 69.3, 0.0]]
    joints = [*ring, [-80.0, 0.0, 0.0], [-40.0, -69.3, 0.0], [40.0, -69.3, 0.0]]
    request = example_request(patient_ref=patient_ref)
    request["frame"] = {"proximal_joints_mm": joints, "distal_joints_mm": joints}
    created = client.post("/v1/plans", json=request)
    assert created.status_code == 201, created.text
    url = f"/v1/plans/{created.json()['id']}/schedule"
    html = client.get(url, headers={"Accept": "text/html"}).text
    assert "6-6 frame" in html and "proximal A1 (80, 0, 0)" in html and "distal B6 (40" in html
    assert client.get(url, headers={"Accept": "application/pdf"}).status_code == 200


# --- the patient's sheet of a clinical case -----------------------------------------------------


def assert_patient_sheet(
    pages: Sequence[str], plan: dict[str, Any], reading_order: Sequence[str]
) -> None:
    """Side and bone, the latency, the check-up rows, the clinic block, the call-if notes, the
    near-range asterisks; no override box; the clinician's figures on the report. ``pages`` as
    laid out (rows on a line), ``reading_order`` as the text flows (columns one after another)."""
    flat = " ".join(" ".join(reading_order).split())
    sheet, report = flat.split("Clinician's report", 1)
    laid_out = " ".join(" ".join(pages).split()).split("Clinician's report", 1)[1]
    assert "Your strut adjustment sheet Right tibia" in sheet
    assert "Surgery on 28 Dec 2026; start 7 days later, on Mon 4 Jan 2027 (day 1)." in sheet
    assert "Check-up at the clinic about every 7 days, on a clinic day" in sheet
    assert "Your clinic Limb Reconstruction Unit" in sheet
    assert "Phone +44 20 7946 0000 Surgeon: Ms A. Surgeon" in sheet
    assert "Stop and call the clinic if" in sheet
    for note in ("a pin site is red, hot, swollen or discharging", "a strut is loose"):
        assert note in sheet, note
    checkups = [s for s in plan["steps"] if s["checkup"]]
    # Day 1 is Monday 4 Jan 2027, one adjustment a day: day 7k is a Sunday, so each check-up
    # is on the Friday before it, day 7k - 2 (the clinic sees patients Monday to Friday), the
    # last adjustment of that day, for every week the correction lasts.
    last_of_day = {s["day"]: s["step"] for s in plan["steps"][1:]}
    every = [last_of_day[d - 2] for d in range(7, max(last_of_day) + 1, 7)]
    assert checkups and [s["step"] for s in checkups] == every
    assert {dt.date.fromisoformat(s["date"]).weekday() for s in checkups} == {4}
    assert any("STOP TURNING AFTER THIS ROW" in line for line in pages)
    for step in checkups:
        note = (
            f"CHECK-UP after adjustment {step['step']}: come to the clinic on "
            f"{plain_date(step['date'])}"
        )
        assert sheet.count(note) == 1, note
    assert sheet.count("CHECK-UP after adjustment") == len(checkups)
    lines = [split_words(line) for line in "\n".join(pages).splitlines()]
    for step in plan["steps"][1:]:
        near = step["near_range_end_struts"]
        wanted = row_tokens(step)
        row = next(
            line
            for line in lines
            if line[:1] == wanted[:1] and is_subsequence(wanted, [w.rstrip("*") for w in line])
        )
        starred = {k for k in range(1, 7) if f"{reading(step['strut_readings_mm'][k - 1])}*" in row}
        assert starred == set(near), (step["step"], row, near)
    # (the 15 mm lengthening from touching ends keeps every strut clear of its range's ends)
    footnote = "* Within 5 mm of the end of the strut's size" in sheet
    assert footnote == any(s["near_range_end_struts"] for s in plan["steps"])
    assert "OVERRIDDEN" not in flat
    for words in (
        "Right tibia; A1 points anterior; coronal angulation 10",
        "varus; axial translation 15 mm short",
        "beta_L -10.00",
        "e_z 0.00 mm",
        "Bone diameter 28 mm",
        "Gap between the bone ends",
        "Smallest strut clearance",
        "Largest joint angle",
        "Latency 7 days",
        "Surgery 2026-12-28",
    ):
        assert words in report or words in laid_out, words
    # the cortex every 45 deg from u' is named anatomically: right tibia, A1 anterior, so u'
    # is anterior and v' lateral (docs/conventions.md)
    compass = ["anterior", "anterolateral", "lateral", "posterolateral", "posterior"]
    compass += ["posteromedial", "medial", "anteromedial"]
    for k, point in enumerate(plan["points_of_interest"]):
        name = f"the {compass[k - 1]} cortex" if 1 <= k <= 8 else point["name"]
        # (a page may break the line after the worst three days' figure)
        words = (
            f"{name}: at most {fmt_fixed(point['max_speed_mm_per_day'])} mm on a "
            f"day, {fmt_fixed(point['worst_window_mean_mm_per_day'])}"
        )
        assert words in report or words in laid_out, words


def test_tibia_printed_by_chromium_is_a_patient_sheet_and_a_report(
    tibia: tuple[TestClient, dict[str, Any]], tmp_path: Path
) -> None:
    tools = tools_or_skip("chromium", "pdftotext", "pdfinfo")
    client, plan = tibia
    assert plan["patient"] == {"side": "right", "bone": "tibia"} and plan["overrides"] == []
    page = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": "text/html"}).text
    assert '@top-right { content: "OVERRIDDEN' not in page and 'class="overrides"' not in page
    pages = print_with_chromium(tools, page, tmp_path)
    flowing = pdf_pages(tools, tmp_path / "prescription.pdf", layout=False)
    assert_patient_sheet(pages, plan, flowing)
    assert_strut_colours_by_number(pages)
    assert_every_row_and_change("\n".join(pages), plan)


def test_tibia_pdf_is_a_patient_sheet_and_a_report(
    tibia: tuple[TestClient, dict[str, Any]], tmp_path: Path
) -> None:
    tools = tools_or_skip("pdftotext", "pdfinfo")
    client, plan = tibia
    response = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": "application/pdf"})
    assert response.status_code == 200
    path = tmp_path / "tibia.pdf"
    path.write_bytes(response.content)
    pages = pdf_pages(tools, path)
    assert_patient_sheet(pages, plan, pdf_pages(tools, path, layout=False))
    assert_strut_colours_by_number(pages)
    assert_every_row_and_change("\n".join(pages), plan)


def test_clinic_notes_and_strut_colours_come_from_the_plan(
    tibia: tuple[TestClient, dict[str, Any]],
) -> None:
    _, plan = tibia
    notes = ["the frame is knocked", "you have a fever"]
    request = {**plan["request"], "clinic": {**plan["request"]["clinic"], "call_if": notes}}
    colours = ["white", "black", "pink", "brown", "grey", "gold"]
    document = Plan.model_validate_json(
        json.dumps(
            {**plan, "request": request, "schedule": {**plan["schedule"], "strut_colours": colours}}
        )
    )
    html = render_html(document)
    sheet = html.split("Clinician's report")[0]
    assert all(f"<li>{note}</li>" in sheet for note in notes)
    assert "a pin site is red" not in sheet
    assert all(
        f'Strut {k} (mm)<span class="clip">{c}</span>' in sheet for k, c in enumerate(colours, 1)
    )
    text = " ".join(
        re.sub(r"\(cid:\d+\)", "", line) for line in render_pdf(document).decode("latin-1").split()
    )
    assert text  # the PDF builds with the clinic's own notes


def test_csv_has_the_path_figures_of_each_step(tibia: tuple[TestClient, dict[str, Any]]) -> None:
    client, plan = tibia
    text = client.get(f"/v1/plans/{plan['id']}/schedule", headers={"Accept": "text/csv"}).text
    rows = list(csv.DictReader(io.StringIO(text, newline="")))
    assert len(rows) == len(plan["steps"])
    for row, step in zip(rows, plan["steps"], strict=True):
        assert row["checkup"] == ("1" if step["checkup"] else "0")
        assert row["near_range_end_struts"] == " ".join(map(str, step["near_range_end_struts"]))
        for key in ("bone_end_separation_mm", "strut_clearance_mm", "max_joint_angle_deg"):
            assert float(row[key]) == step[key], key


def test_plain_words_of_the_view() -> None:
    from service.render.view import OVERRIDE_TEXT, ordinal
    from service.render.view import plain_date as view_date

    assert [ordinal(n) for n in (1, 2, 3, 4, 11, 12, 13, 21, 22)] == [
        "1st",
        "2nd",
        "3rd",
        "4th",
        "11th",
        "12th",
        "13th",
        "21st",
        "22nd",
    ]
    assert view_date(datetime.date(2026, 12, 28)) == "28 Dec 2026"
    assert view_date(datetime.date(2027, 1, 4), with_weekday=True) == "Mon 4 Jan 2027"
    assert view_date(None) == ""
    assert OVERRIDE_TEXT["rate_limit"] == "Rate limit overridden by the surgeon"
    assert set(OVERRIDE_TEXT) == {"rate_limit", "bone_contact", "measurement_mismatch"}


def test_latency_without_dates_and_no_clinic(
    tibia: tuple[TestClient, dict[str, Any]],
) -> None:
    """Without a start date the sheet counts from the surgery; without a clinic it leaves room
    for one and prints the default call-if notes."""
    _, plan = tibia
    schedule = {**plan["schedule"], "start_date": None, "end_date": None, "surgery_date": None}
    steps = [{**step, "date": None} for step in plan["steps"]]
    request = {**plan["request"], "clinic": None}
    document = Plan.model_validate_json(
        json.dumps({**plan, "schedule": schedule, "steps": steps, "request": request})
    )
    sheet = render_html(document).split("Clinician's report")[0]
    assert "Day 1 is 7 days after surgery." in sheet
    assert "Ask the clinic to write its name and phone number here" in sheet
    assert "a strut is loose, broken or will not turn" in sheet
    first = next(s["step"] for s in steps if s["checkup"])
    assert f"CHECK-UP after adjustment {first}: come to the clinic and bring this sheet." in sheet
    assert render_pdf(document).startswith(b"%PDF-")


def test_three_overrides_fit_the_box_on_every_pdf_page(
    example2: tuple[TestClient, dict[str, Any]], tmp_path: Path
) -> None:
    tools = tools_or_skip("pdftotext", "pdfinfo")
    _, plan = example2
    overrides = ["rate_limit", "bone_contact", "measurement_mismatch"]
    document = Plan.model_validate_json(json.dumps({**plan, "overrides": overrides}))
    path = tmp_path / "three.pdf"
    path.write_bytes(render_pdf(document))
    pages = pdf_pages(tools, path)
    assert_overrides_on_every_page(pages)
    assert all("Measurement mismatch check overridden by the surgeon" in p for p in pages)
    html = render_html(document)
    # In the on-screen box and in the print pages' margin box (a CSS string).
    assert html.count("Measurement mismatch check overridden by the surgeon") == 2
    assert "margin: 34mm 12mm 14mm 12mm" in html


def test_a_sheet_without_readings_asks_to_check_them_and_is_provisional(
    make_client: Any, settings: Any
) -> None:
    client = make_client(settings, real=True)
    request = safe_request(patient_ref="MRN-provisional", uncertainty_trials=0)
    request.pop("frame_state", None)
    plan = client.post("/v1/plans", json=request).json()
    assert not plan["step_0_from_readings"]
    sheet = " ".join(client.get(f"/v1/plans/{plan['id']}/schedule?format=html").text.split())
    assert (
        "check that the struts read these numbers before day 1; if any differs by half a "
        "graduation or more, do not start: call the clinic" in sheet
    )
    assert "PROVISIONAL" in sheet
    assert "sets the struts" not in sheet and "set at the operation" not in sheet.lower()


class _VisibleText(HTMLParser):
    """The text a browser shows of a page: everything but style and script."""

    def __init__(self) -> None:
        super().__init__()
        self.parts: list[str] = []
        self._hidden = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._hidden += tag in ("style", "script")

    def handle_endtag(self, tag: str) -> None:
        self._hidden -= tag in ("style", "script")

    def handle_data(self, data: str) -> None:
        if not self._hidden:
            self.parts.append(data)


def test_no_sheet_asks_to_set_the_struts_or_prints_a_hex_colour(
    tibia: tuple[TestClient, dict[str, Any]], tmp_path: Path
) -> None:
    """The tibial case on the illustrative catalogue (sizes coloured by hex codes): every page
    carries the catalogue's band, colours are words, cortex points anatomical, reading
    columns in mm; nothing asks anyone to set the struts to the computed numbers."""
    client, plan = tibia
    assert plan["schedule"]["strut_catalogue_illustrative"] is True
    html = client.get(f"/v1/plans/{plan['id']}/schedule?format=html").text
    parser = _VisibleText()
    parser.feed(html)
    texts = [" ".join(" ".join(parser.parts).split())]
    tools = tools_or_skip("pdftotext", "pdfinfo")
    path = tmp_path / "tibia.pdf"
    path.write_bytes(client.get(f"/v1/plans/{plan['id']}/schedule?format=pdf").content)
    pages = pdf_pages(tools, path)
    assert all("ILLUSTRATIVE STRUT CATALOGUE: NOT FOR CLINICAL USE" in p for p in pages)
    texts.append(" ".join(" ".join(pages).split()))
    for text in texts:
        assert "sets the struts" not in text and "set the struts" not in text
        assert not re.search(r"#[0-9a-fA-F]{3,6}\b", text), "a hex colour"
        assert "deg from u'" not in text
        # right tibia, A1 anterior: u' anterior, v' lateral (docs/conventions.md)
        for name in ("anterior", "anterolateral", "lateral", "posteromedial", "medial"):
            assert f"the {name} cortex" in text, name
        assert "Strut 1 (mm)" in text and "Reading at step 0 (mm)" in text
        assert "ILLUSTRATIVE STRUT CATALOGUE: NOT FOR CLINICAL USE" in text
    # the catalogue's sizes by colour word: #2f855a is a green, #d69e2e a yellow
    assert "green" in texts[0]
