"""Radiographs through the API: stored de-identified and audited, read back, refused clearly,
and the landmarks placed on a pair of them measured.

The DICOM file is pydicom's own test file ``CT_small.dcm`` (a real CT slice with a patient
name, IDs, an institution and private elements); what it held is read from the file itself.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pydicom
import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from PIL import Image
from pydicom.data import get_testdata_file
from pydicom.dataset import Dataset, FileMetaDataset
from sqlalchemy.exc import DBAPIError

from gsfixator_core.geometry.rotation import rot_matrix
from service.auth.canonical import sha256_hex
from service.db.engine import Database
from service.examples import safe_request
from service.radiographs.repository import RadiographRepository
from service.settings import Settings
from tests.core.test_landmarks import (
    AP,
    LATERAL,
    Limb,
    clinical_limb,
    gxyz,
    ring_scale,
    with_distal_ring,
)
from tests.service.conftest import KeyMaker, bearer

CT_SMALL = Path(str(get_testdata_file("CT_small.dcm")))


@pytest.fixture
def database(database_url: str) -> Iterator[Database]:
    db = Database.connect(database_url, pool_size=2)
    yield db
    db.dispose()


def png_bytes(width: int = 640, height: int = 480) -> bytes:
    gradient = np.tile(np.linspace(0, 255, width, dtype=np.uint8), (height, 1))
    out = io.BytesIO()
    Image.fromarray(gradient).save(out, format="PNG")
    return out.getvalue()


def upload(
    client: TestClient, data: bytes, patient_ref: str, view: str = "ap", **headers: str
) -> object:
    return client.post(
        "/v1/radiographs",
        params={"view": view, "patient_ref": patient_ref},
        content=data,
        headers={"Content-Type": "application/octet-stream", **headers},
    )


def test_a_dicom_file_is_stored_deidentified_with_its_pixel_spacing(
    client: TestClient, patient_ref: str, database: Database
) -> None:
    original = pydicom.dcmread(CT_SMALL)
    assert original.PatientName and original.PatientID and original.InstitutionName
    answer = client.post(
        "/v1/radiographs",
        params={"view": "lateral", "patient_ref": patient_ref},
        content=CT_SMALL.read_bytes(),
        headers={"Content-Type": "application/dicom"},
    )
    assert answer.status_code == 201, answer.text
    described = answer.json()
    assert answer.headers["Location"] == f"/v1/radiographs/{described['id']}"
    assert described["media_type"] == "application/dicom"
    assert described["view"] == "lateral"
    assert (described["width_px"], described["height_px"]) == (original.Columns, original.Rows)
    assert described["pixel_spacing_mm"] == [float(v) for v in original.PixelSpacing]
    assert described["upload_sha256"] == sha256_hex(CT_SMALL.read_bytes())
    for keyword in ("PatientName", "PatientID", "OtherPatientIDsSequence", "InstitutionName"):
        assert keyword in described["removed_elements"]
    assert "private elements" in described["removed_elements"]

    with database.sessions() as session:
        stored = RadiographRepository(session).get(described["id"])
    assert stored is not None
    assert sha256_hex(stored.data) == described["sha256"]
    kept = pydicom.dcmread(io.BytesIO(stored.data))
    assert str(kept.PatientName) == patient_ref and kept.PatientID == patient_ref
    assert kept.PatientIdentityRemoved == "YES"
    assert "PatientBirthDate" not in kept and "InstitutionName" not in kept
    assert "OtherPatientIDsSequence" not in kept
    assert not any(element.tag.is_private for element in kept.iterall())
    assert kept.SOPInstanceUID != original.SOPInstanceUID
    assert kept.file_meta.MediaStorageSOPInstanceUID == kept.SOPInstanceUID
    for secret in (str(original.PatientName), original.PatientID, original.InstitutionName):
        assert secret.encode() not in stored.data
    np.testing.assert_array_equal(kept.pixel_array, original.pixel_array)

    # The description again, and the image for display.
    again = client.get(f"/v1/radiographs/{described['id']}")
    assert again.status_code == 200 and again.json() == described
    image = client.get(described["image_url"])
    assert image.status_code == 200 and image.headers["content-type"] == "image/png"
    with Image.open(io.BytesIO(image.content)) as shown:
        assert shown.size == (original.Columns, original.Rows)


def test_the_dicom_spacing_calibrates_a_view_by_its_magnification(
    client: TestClient, patient_ref: str
) -> None:
    described = upload(client, CT_SMALL.read_bytes(), patient_ref, view="lateral").json()  # type: ignore[attr-defined]
    row, column = (float(v) for v in pydicom.dcmread(CT_SMALL).PixelSpacing)
    body = measure_body()
    body["lateral"]["radiograph_id"] = described["id"]
    body["lateral"]["calibration"] = {"method": "pixel_spacing", "magnification": 1.25}
    answer = client.post("/v1/radiographs/measure", json=body)
    # The CT slice's spacing is not the drawing's: the views disagree, and the answer says so
    # naming the lateral view's calibration; the scale it used is the file's over 1.25.
    assert answer.status_code == 422, answer.text
    assert answer.json()["errors"][0]["pointer"] == "/lateral/calibration"
    body["lateral"]["calibration"]["pixel_spacing_mm"] = [
        LATERAL.detector_mm_per_px,
        LATERAL.detector_mm_per_px,
    ]
    body["lateral"]["calibration"]["magnification"] = LATERAL.magnification
    answer = client.post("/v1/radiographs/measure", json=body)
    assert answer.status_code == 200, answer.text
    scale = answer.json()["mm_per_px"]["lateral"]
    assert scale == pytest.approx([LATERAL.detector_mm_per_px / LATERAL.magnification] * 2)
    assert (row, column) != (0.0, 0.0)


def test_a_png_is_stored_without_its_metadata(client: TestClient, patient_ref: str) -> None:
    picture = Image.fromarray(np.full((300, 400), 128, dtype=np.uint8))
    out = io.BytesIO()
    info = __import__("PIL.PngImagePlugin", fromlist=["PngInfo"]).PngInfo()
    info.add_text("Comment", "Jane Doe, born 1970-01-01")
    picture.save(out, format="PNG", pnginfo=info)
    answer = upload(client, out.getvalue(), patient_ref)
    assert answer.status_code == 201  # type: ignore[attr-defined]
    described = answer.json()  # type: ignore[attr-defined]
    assert described["media_type"] == "image/png" and described["pixel_spacing_mm"] is None
    image = client.get(described["image_url"]).content
    assert b"Jane Doe" not in image
    with Image.open(io.BytesIO(image)) as shown:
        assert shown.size == (400, 300)


def test_a_jpeg_is_accepted(client: TestClient, patient_ref: str) -> None:
    out = io.BytesIO()
    Image.fromarray(np.full((120, 160, 3), 90, dtype=np.uint8)).save(out, format="JPEG")
    answer = upload(client, out.getvalue(), patient_ref)
    assert answer.status_code == 201  # type: ignore[attr-defined]
    assert answer.json()["width_px"] == 160  # type: ignore[attr-defined]


def test_what_is_not_an_image_is_refused(client: TestClient, patient_ref: str) -> None:
    answer = upload(client, b"%PDF-1.4 not a radiograph", patient_ref)
    assert answer.status_code == 422  # type: ignore[attr-defined]
    assert answer.headers["content-type"] == "application/problem+json"  # type: ignore[attr-defined]
    assert answer.json()["code"] == "not_an_image"  # type: ignore[attr-defined]
    assert upload(client, b"", patient_ref).json()["code"] == "not_an_image"  # type: ignore[attr-defined]


def test_a_dicom_file_without_pixel_data_is_refused(client: TestClient, patient_ref: str) -> None:
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = pydicom.uid.UID("1.2.840.10008.5.1.4.1.1.88.11")  # Basic SR
    meta.MediaStorageSOPInstanceUID = pydicom.uid.generate_uid()
    meta.TransferSyntaxUID = pydicom.uid.ExplicitVRLittleEndian
    report = Dataset()
    report.file_meta = meta
    report.PatientName = "Doe^Jane"
    report.SOPClassUID = meta.MediaStorageSOPClassUID
    report.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    out = io.BytesIO()
    report.save_as(out, enforce_file_format=True)
    answer = upload(client, out.getvalue(), patient_ref)
    assert answer.status_code == 422  # type: ignore[attr-defined]
    assert answer.json()["code"] == "dicom_without_pixels"  # type: ignore[attr-defined]
    assert "no image" in answer.json()["detail"]  # type: ignore[attr-defined]


def test_a_radiograph_over_the_limit_is_refused(
    make_client: Callable[..., TestClient], database_url: str, tmp_path: Path, patient_ref: str
) -> None:
    limit = 1024 * 1024
    small = make_client(
        Settings(
            database_url=database_url, data_dir=tmp_path, auth="off", max_radiograph_bytes=limit
        )
    )
    answer = upload(small, b"\0" * (limit + 1), patient_ref)
    assert answer.status_code == 413  # type: ignore[attr-defined]
    assert answer.json()["values"]["max_body_bytes"] == limit  # type: ignore[attr-defined]
    # The limit is the radiographs' own: a body over the JSON limit (1 MiB) but under it passes.
    big = png_bytes(2000, 1500)
    assert upload(small, big, patient_ref).status_code == 201  # type: ignore[attr-defined]


def test_the_upload_is_audited_with_the_stored_files_hash(
    client: TestClient, patient_ref: str, database: Database
) -> None:
    described = upload(client, png_bytes(), patient_ref).json()  # type: ignore[attr-defined]
    with database.sessions() as session:
        entry = session.execute(
            sa.text(
                "SELECT action, status, document_sha256 FROM audit_log WHERE document_sha256 = :sha"
            ),
            {"sha": described["sha256"]},
        ).one()
    assert tuple(entry) == ("radiograph.create", 201, described["sha256"])


def test_radiographs_cannot_be_updated_or_deleted(
    client: TestClient, patient_ref: str, database: Database
) -> None:
    described = upload(client, png_bytes(), patient_ref).json()  # type: ignore[attr-defined]
    for statement in (
        "UPDATE radiographs SET view = 'lateral' WHERE id = :id",
        "DELETE FROM radiographs WHERE id = :id",
    ):
        with pytest.raises(DBAPIError, match="insert-only"), database.engine.begin() as c:
            c.execute(sa.text(statement), {"id": described["id"]})


def test_roles_are_those_of_plans(
    make_client: Callable[..., TestClient],
    auth_settings: Settings,
    make_key: KeyMaker,
    patient_ref: str,
) -> None:
    client = make_client(auth_settings)
    integration, other, clinician = (
        make_key("integration"),
        make_key("integration"),
        make_key("clinician"),
    )
    assert upload(client, png_bytes(), patient_ref, **bearer(clinician)).status_code == 403  # type: ignore[attr-defined]
    stored = upload(client, png_bytes(), patient_ref, **bearer(integration))
    assert stored.status_code == 201  # type: ignore[attr-defined]
    path = f"/v1/radiographs/{stored.json()['id']}"  # type: ignore[attr-defined]
    assert client.get(path, headers=bearer(integration)).status_code == 200
    assert client.get(path, headers=bearer(clinician)).status_code == 200
    assert client.get(path, headers=bearer(other)).status_code == 404
    assert client.get(path + "/image.png", headers=bearer(other)).status_code == 404
    assert client.get(path).status_code == 401


def test_an_unknown_radiograph_is_404(client: TestClient) -> None:
    answer = client.get("/v1/radiographs/00000000-0000-4000-8000-000000000000")
    assert answer.status_code == 404 and answer.json()["code"] == "radiograph_not_found"


def _view(limb_view: object) -> dict[str, object]:
    v = limb_view.__dict__
    return {
        "image_right": v["image_right"],
        "proximal_axis_px": np.asarray(v["proximal_axis_px"]).tolist(),
        "distal_axis_px": np.asarray(v["distal_axis_px"]).tolist(),
        "proximal_end_px": np.asarray(v["proximal_end_px"]).tolist(),
        "distal_end_px": np.asarray(v["distal_end_px"]).tolist(),
        "ring_centre_px": np.asarray(v["ring_centre_px"]).tolist(),
        "ring_plane_px": np.asarray(v["ring_plane_px"]).tolist(),
        "a1_px": np.asarray(v["a1_px"]).tolist(),
        **{
            name: np.asarray(v[name]).tolist()
            for name in ("distal_ring_centre_px", "b1_px")
            if v[name] is not None
        },
    }


def measure_body(limb: Limb | None = None) -> dict[str, dict[str, object] | str]:
    """The drawn limb of tests/core/test_landmarks.py (A1 20 deg from anterior, right), both
    views calibrated on the ring (its 180 mm diameter)."""
    limb = limb or clinical_limb(20.0)
    body: dict[str, object] = {"side": "right", "bone": "tibia"}
    for name, camera in (("ap", AP), ("lateral", LATERAL)):
        view = _view(limb.landmarks(camera, ring_scale(camera)))
        view["calibration"] = {
            "method": "ring",
            "points_px": camera.ring_diameter_px().tolist(),
            "diameter_mm": 180.0,
        }
        body[name] = view
    body["axial_rotation"] = {"deg": 5, "type": "external"}
    return body  # type: ignore[return-value]


def test_measured_landmarks_give_the_drawn_deformity_as_a_plan_takes_it(
    client: TestClient,
) -> None:
    answer = client.post("/v1/radiographs/measure", json=measure_body())
    assert answer.status_code == 200, answer.text
    got = answer.json()
    d = got["deformity"]
    # The drawing: 12 varus, 7 recurvatum, 4 medial, 3 posterior, 15 short; 5 external given.
    assert d["side"] == "right" and d["bone"] == "tibia"
    assert d["a1_angle_deg"] == pytest.approx(20.0, abs=0.5)
    assert d["coronal_angulation"]["type"] == "varus"
    assert d["coronal_angulation"]["deg"] == pytest.approx(12.0, abs=0.5)
    assert d["sagittal_angulation"]["type"] == "recurvatum"
    assert d["sagittal_angulation"]["deg"] == pytest.approx(7.0, abs=0.5)
    assert d["axial_rotation"] == {"deg": 5.0, "type": "external"}
    assert d["coronal_translation"]["type"] == "medial"
    assert d["coronal_translation"]["mm"] == pytest.approx(4.0, abs=0.5)
    assert d["sagittal_translation"]["type"] == "posterior"
    assert d["sagittal_translation"]["mm"] == pytest.approx(3.0, abs=0.5)
    assert d["axial_translation"]["type"] == "short"
    assert d["axial_translation"]["mm"] == pytest.approx(15.0, abs=0.5)
    # The ring centre 6 mm anterior, 9 mm medial and 45 mm proximal of K; A1 20 deg external of
    # anterior.
    offsets = got["frame_offsets"]
    assert offsets["ap"]["type"] == "medial"
    assert offsets["ap"]["mm"] == pytest.approx(9.0, abs=1.0)
    assert offsets["lateral"]["type"] == "anterior"
    assert offsets["lateral"]["mm"] == pytest.approx(6.0, abs=1.0)
    assert offsets["axial"]["type"] == "proximal"
    assert offsets["axial"]["mm"] == pytest.approx(45.0, abs=1.0)
    assert got["a1_direction"] == "anterior"
    assert offsets["rotary"]["type"] == "external"
    assert offsets["rotary"]["deg"] == pytest.approx(20.0, abs=0.5)


def test_a_misplaced_landmark_is_refused_at_its_pointer(client: TestClient) -> None:
    body = measure_body()
    ap = body["ap"]
    assert isinstance(ap, dict)
    first = ap["distal_axis_px"][0]  # type: ignore[index]
    ap["distal_axis_px"] = [first, [first[0] + 1, first[1]]]
    answer = client.post("/v1/radiographs/measure", json=body)
    assert answer.status_code == 422
    assert answer.json()["errors"][0]["pointer"] == "/ap/distal_axis_px"


def test_a_plan_from_the_landmarks_mounts_the_distal_ring_where_the_drawing_has_it(
    make_client: Callable[..., TestClient], settings: Settings, patient_ref: str
) -> None:
    # The drawn limb with K 120 mm below the reference ring and a distal ring mounted 90 mm
    # along the distal fragment, 4 mm off its axis, B1 towards A1's side: the plan's mounting
    # pose (step 0) must put the distal ring's centre and its joint B1 where the drawing does.
    limb = with_distal_ring(clinical_limb(20.0, distal_of_ring_mm=120.0), 90.0, 4.0, 20.0)
    client = make_client(settings, real=True)
    measured = client.post("/v1/radiographs/measure", json=measure_body(limb))
    assert measured.status_code == 200, measured.text
    got = measured.json()
    paper = got["paper_measurements"]
    request = safe_request(patient_ref=patient_ref, uncertainty_trials=0)
    request["deformity"] = got["deformity"]
    request["measurements"] = {
        name: paper[name]
        for name in ("b_mm", "q_x_mm", "q_y_mm", "c_L_mm", "r_x_mm", "r_y_mm", "delta_0_deg")
    }
    request["measurements"]["bone_diameter_mm"] = 30
    # the ends as the films show them: the drawn shortening is the fragments overlapping
    assert got["bone_end_gap_mm"] == pytest.approx(-15.0, abs=0.5)  # drawn 15 mm short
    request["measurements"]["bone_end_gap_mm"] = got["bone_end_gap_mm"]
    planned = client.post("/v1/plans", json=request)
    assert planned.status_code == 201, planned.text
    step0 = planned.json()["steps"][0]
    centre = gxyz(limb.distal_ring_centre, "right", 20.0)  # type: ignore[arg-type]
    assert step0["distal_ring_center_mm"] == pytest.approx(list(centre), abs=1.0)
    towards_b1 = gxyz(limb.b1 - limb.distal_ring_centre, "right", 20.0)  # type: ignore[operator]
    e_u = rot_matrix(*np.radians(step0["rotation_deg"]))[:, 0]
    angle = np.degrees(np.arccos(e_u @ towards_b1 / np.linalg.norm(towards_b1)))
    assert angle < 1.0


@pytest.mark.parametrize(
    "damaged",
    [
        b"\0" * 128 + b"DICM" + b"\xff" * 64,  # a DICOM preamble and garbage
        CT_SMALL.read_bytes()[:2000],  # a DICOM file cut short
        png_bytes()[:300],  # a PNG cut short
        b"\x89PNG\r\n\x1a\n" + b"\0" * 40,  # a PNG signature and garbage
    ],
)
def test_a_damaged_file_is_refused_not_failed(
    client: TestClient, patient_ref: str, damaged: bytes
) -> None:
    answer = upload(client, damaged, patient_ref)
    assert answer.status_code == 422, answer.text  # type: ignore[attr-defined]
    assert answer.json()["code"] in ("not_an_image", "dicom_without_pixels")  # type: ignore[attr-defined]
