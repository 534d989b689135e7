"""The de-identification of DICOM uploads, on every image of pydicom's own test files this
service reads: the direct identifiers of the Basic Application Level Confidentiality Profile
(DICOM PS3.15 Annex E, table E.1-1) that a file carries are gone from what is stored, at any
depth, and the patient's name and ID are the plan's reference.

The identifiers are listed here from the standard's table, not from the code; what each file
held is read from the file itself.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import pydicom
import pytest
from pydicom.data import get_testdata_file
from pydicom.datadict import tag_for_keyword
from pydicom.dataset import Dataset

from service.radiographs.images import ImageRefused, stored_image

#: The direct identifiers of Annex E's basic profile (table E.1-1): the patient's names, birth,
#: identifiers, addresses and telephones, other persons' names (physicians, operators,
#: performers, observers, authors), the institution, the identifiers of the study, its
#: requests and procedure steps, and the devices'; with the dates and times of the study.
DIRECT_IDENTIFIERS = (
    # the patient
    "PatientName",
    "PatientID",
    "PatientBirthDate",
    "PatientBirthTime",
    "PatientBirthName",
    "PatientMotherBirthName",
    "OtherPatientIDs",
    "OtherPatientIDsSequence",
    "OtherPatientNames",
    "IssuerOfPatientID",
    "PatientAddress",
    "PatientTelephoneNumbers",
    "MedicalRecordLocator",
    "MilitaryRank",
    "ResponsiblePerson",
    "PatientInsurancePlanCodeSequence",
    "AdmissionID",
    "ServiceEpisodeID",
    # other persons
    "ReferringPhysicianName",
    "ReferringPhysicianAddress",
    "ReferringPhysicianTelephoneNumbers",
    "PhysiciansOfRecord",
    "PerformingPhysicianName",
    "NameOfPhysiciansReadingStudy",
    "RequestingPhysician",
    "OperatorsName",
    "ContentCreatorName",
    "VerifyingObserverName",
    "PersonName",
    "ScheduledPerformingPhysicianName",
    "HumanPerformerName",
    # the institution
    "InstitutionName",
    "InstitutionAddress",
    "InstitutionalDepartmentName",
    # the study, its requests and procedure steps, the devices
    "AccessionNumber",
    "StudyID",
    "RequestedProcedureID",
    "PerformedProcedureStepID",
    "RequestAttributesSequence",
    "StationName",
    "DeviceSerialNumber",
    # when
    "StudyDate",
    "StudyTime",
    "SeriesDate",
    "SeriesTime",
    "AcquisitionDate",
    "AcquisitionTime",
    "AcquisitionDateTime",
    "ContentDate",
    "ContentTime",
    "InstanceCreationDate",
    "InstanceCreationTime",
    "PerformedProcedureStepStartDate",
    "PerformedProcedureStepStartTime",
)
#: Identifiers whose text must not be anywhere in the stored file (dates and times may well
#: recur in values that are not identifying, a UID say).
TEXT_IDENTIFIERS = tuple(k for k in DIRECT_IDENTIFIERS if not k.endswith(("Date", "Time")))
PATIENT_REF = "MRN-DEID-0001"


def _readable_images() -> list[Path]:
    """pydicom's test files shipped with it (not those it downloads) that hold an image."""
    shipped = Path(str(get_testdata_file("CT_small.dcm"))).parent
    paths = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # some test files are deliberately not conformant
        for path in sorted(shipped.glob("*.dcm")):
            try:
                ds = pydicom.dcmread(path)
            except Exception:  # a test file of a broken DICOM: not an image to store
                continue
            if "PixelData" in ds:
                paths.append(path)
    return paths


IMAGES = _readable_images()


def _carried(dataset: Dataset) -> dict[str, list[str]]:
    """The direct identifiers a dataset carries at any depth, with their texts."""
    found: dict[str, list[str]] = {}
    for element in dataset.iterall():
        if element.keyword in DIRECT_IDENTIFIERS:
            value = "" if element.VR == "SQ" else str(element.value)
            found.setdefault(element.keyword, []).append(value)
    return found


def test_the_identifiers_are_the_standards_names() -> None:
    assert all(tag_for_keyword(keyword) is not None for keyword in DIRECT_IDENTIFIERS)
    assert len(IMAGES) >= 20  # pydicom ships dozens of images


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize("path", IMAGES, ids=[p.name for p in IMAGES])
def test_no_direct_identifier_is_stored(path: Path) -> None:
    original = pydicom.dcmread(path)
    carried = _carried(original)
    try:
        stored = stored_image(path.read_bytes(), PATIENT_REF)
    except ImageRefused as refused:
        # a compression this service does not decode, no rows: refused, nothing stored
        assert refused.code in ("not_an_image", "image_too_large")
        return
    kept = pydicom.dcmread(io.BytesIO(stored.data))
    left = _carried(kept)
    assert left.pop("PatientName", [PATIENT_REF]) == [PATIENT_REF]
    assert left.pop("PatientID", [PATIENT_REF]) == [PATIENT_REF]
    assert left == {}, f"{path.name} keeps {sorted(left)}"
    # nor is any identifier's text the value of another element (a copy left elsewhere)
    values = {str(e.value).strip() for e in kept.iterall() if e.VR != "SQ"}
    for keyword, texts in carried.items():
        if keyword in TEXT_IDENTIFIERS:
            if keyword in original:  # one in a sequence goes with its sequence
                assert keyword in stored.removed_elements
            for text in texts:
                if len(text.strip()) >= 4 and text.strip() != PATIENT_REF:  # "1" recurs
                    assert text.strip() not in values, (path.name, keyword)
    assert not any(element.tag.is_private for element in kept.iterall())
    # the 128 bytes before "DICM" are free for anything (a TIFF header, a name): zeroed
    assert stored.data[:128] == bytes(128)
