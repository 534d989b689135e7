"""An uploaded radiograph read, checked and made safe to store, and its image for display.

DICOM files are read with pydicom: the identifying elements of the Basic Application Level
Confidentiality Profile (DICOM PS3.15 Annex E) that radiographs carry are removed (names, birth
date, identifiers, addresses, institution, physicians and operators, the dates and times of the
study, private elements, at any depth), the study, series and instance UIDs replaced by new
ones, and the patient reference of the plan written as the patient's name and ID. PNG and JPEG
files are read with Pillow and stored as PNG without their metadata (EXIF, text chunks).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
import pydicom
import pydicom.uid
from PIL import Image, UnidentifiedImageError
from pydicom.dataset import Dataset
from pydicom.errors import InvalidDicomError
from pydicom.pixels.processing import apply_modality_lut, apply_voi_lut

__all__ = [
    "DEIDENTIFIED_KEYWORDS",
    "MAX_PIXELS",
    "ImageRefused",
    "StoredImage",
    "display_png",
    "stored_image",
]

#: Largest image accepted, pixels (a 43 x 43 cm detector at 0.1 mm is 18.5 million).
MAX_PIXELS: Final = 60_000_000

#: The attributes of the Basic Application Level Confidentiality Profile (DICOM PS3.15 Annex E,
#: table E.1-1) a radiograph may carry, removed at every depth (the profile removes, empties or
#: replaces each; the patient's name and ID are then written again as the plan's reference):
#: names, identifiers, birth, addresses and telephones, the institution, physicians, operators
#: and devices, the dates and times of the study, and the free texts that may name the patient.
DEIDENTIFIED_KEYWORDS: Final[tuple[str, ...]] = (
    "AccessionNumber",
    "AcquisitionComments",
    "AcquisitionDate",
    "AcquisitionDateTime",
    "AcquisitionDeviceProcessingDescription",
    "AcquisitionTime",
    "ActualHumanPerformersSequence",
    "AdditionalPatientHistory",
    "AdmissionID",
    "AdmittingDate",
    "AdmittingDiagnosesCodeSequence",
    "AdmittingDiagnosesDescription",
    "AdmittingTime",
    "Allergies",
    "AuthorObserverSequence",
    "BranchOfService",
    "CassetteID",
    "ContentCreatorIdentificationCodeSequence",
    "ContentCreatorName",
    "ContentDate",
    "ContentTime",
    "ContributionDescription",
    "CountryOfResidence",
    "CurrentPatientLocation",
    "CustodialOrganizationSequence",
    "DerivationDescription",
    "DetectorID",
    "DeviceSerialNumber",
    "DeviceUID",
    "DigitalSignaturesSequence",
    "DischargeDiagnosisDescription",
    "DistributionAddress",
    "DistributionName",
    "EthnicGroup",
    "FrameOfReferenceUID",
    "GantryID",
    "GeneratorID",
    "HumanPerformerName",
    "HumanPerformerOrganization",
    "IconImageSequence",
    "IdentifyingComments",
    "ImageComments",
    "ImagePresentationComments",
    "ImagingServiceRequestComments",
    "Impressions",
    "InstanceCreationDate",
    "InstanceCreationTime",
    "InstanceCreatorUID",
    "InstitutionAddress",
    "InstitutionCodeSequence",
    "InstitutionName",
    "InstitutionalDepartmentName",
    "InsurancePlanIdentification",
    "IntendedRecipientsOfResultsIdentificationSequence",
    "InterpretationApproverSequence",
    "InterpretationAuthor",
    "InterpretationDiagnosisDescription",
    "InterpretationIDIssuer",
    "InterpretationRecorder",
    "InterpretationText",
    "InterpretationTranscriber",
    "IssuerOfAdmissionID",
    "IssuerOfPatientID",
    "IssuerOfServiceEpisodeID",
    "LastMenstrualDate",
    "MedicalAlerts",
    "MedicalRecordLocator",
    "MilitaryRank",
    "ModifiedAttributesSequence",
    "ModifiedImageDescription",
    "ModifyingDeviceID",
    "NameOfPhysiciansReadingStudy",
    "NamesOfIntendedRecipientsOfResults",
    "Occupation",
    "OperatorIdentificationSequence",
    "OperatorsName",
    "OrderCallbackPhoneNumber",
    "OrderEnteredBy",
    "OrderEntererLocation",
    "OriginalAttributesSequence",
    "OtherPatientIDs",
    "OtherPatientIDsSequence",
    "OtherPatientNames",
    "ParticipantSequence",
    "PatientAddress",
    "PatientAge",
    "PatientBirthDate",
    "PatientBirthName",
    "PatientBirthTime",
    "PatientComments",
    "PatientID",
    "PatientInstitutionResidence",
    "PatientInsurancePlanCodeSequence",
    "PatientMotherBirthName",
    "PatientName",
    "PatientPrimaryLanguageCodeSequence",
    "PatientReligiousPreference",
    "PatientSex",
    "PatientSexNeutered",
    "PatientSize",
    "PatientState",
    "PatientTelephoneNumbers",
    "PatientTransportArrangements",
    "PatientWeight",
    "PerformedLocation",
    "PerformedProcedureStepDescription",
    "PerformedProcedureStepID",
    "PerformedProcedureStepStartDate",
    "PerformedProcedureStepStartTime",
    "PerformedStationAETitle",
    "PerformedStationName",
    "PerformingPhysicianIdentificationSequence",
    "PerformingPhysicianName",
    "PersonAddress",
    "PersonIdentificationCodeSequence",
    "PersonName",
    "PersonTelephoneNumbers",
    "PhysicianApprovingInterpretation",
    "PhysiciansOfRecord",
    "PhysiciansOfRecordIdentificationSequence",
    "PhysiciansReadingStudyIdentificationSequence",
    "PlateID",
    "PreMedication",
    "PregnancyStatus",
    "ProtocolName",
    "ReasonForStudy",
    "ReasonForTheImagingServiceRequest",
    "ReferencedPatientAliasSequence",
    "ReferencedPatientSequence",
    "ReferencedStudySequence",
    "ReferringPhysicianAddress",
    "ReferringPhysicianIdentificationSequence",
    "ReferringPhysicianName",
    "ReferringPhysicianTelephoneNumbers",
    "RegionOfResidence",
    "RequestAttributesSequence",
    "RequestedContrastAgent",
    "RequestedProcedureComments",
    "RequestedProcedureDescription",
    "RequestedProcedureID",
    "RequestedProcedureLocation",
    "RequestingPhysician",
    "RequestingService",
    "ResponsibleOrganization",
    "ResponsiblePerson",
    "ResultsComments",
    "ResultsDistributionListSequence",
    "ResultsIDIssuer",
    "ReviewerName",
    "ScheduledHumanPerformersSequence",
    "ScheduledPatientInstitutionResidence",
    "ScheduledPerformingPhysicianIdentificationSequence",
    "ScheduledPerformingPhysicianName",
    "ScheduledProcedureStepDescription",
    "ScheduledProcedureStepLocation",
    "ScheduledProcedureStepStartDate",
    "ScheduledProcedureStepStartTime",
    "ScheduledStationAETitle",
    "ScheduledStationName",
    "ScheduledStudyLocation",
    "ScheduledStudyLocationAETitle",
    "SeriesDate",
    "SeriesDescription",
    "SeriesTime",
    "ServiceEpisodeDescription",
    "ServiceEpisodeID",
    "SmokingStatus",
    "SpecialNeeds",
    "StationName",
    "StudyComments",
    "StudyDate",
    "StudyDescription",
    "StudyID",
    "StudyIDIssuer",
    "StudyTime",
    "TextComments",
    "TextString",
    "TimezoneOffsetFromUTC",
    "TopicAuthor",
    "TopicKeywords",
    "TopicSubject",
    "TopicTitle",
    "VerifyingObserverIdentificationCodeSequence",
    "VerifyingObserverName",
    "VerifyingObserverSequence",
    "VerifyingOrganization",
    "VisitComments",
)
#: UIDs that link the file to the hospital's records, replaced by new ones.
_REPLACED_UIDS: Final = ("StudyInstanceUID", "SeriesInstanceUID", "SOPInstanceUID")

StoredMediaType = Literal["application/dicom", "image/png"]


class ImageRefused(ValueError):
    """An upload that is not a usable radiograph; ``code`` names why."""

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


@dataclass(frozen=True)
class StoredImage:
    """What is stored of an upload.

    Attributes
    ----------
    data : bytes
        The file stored: the de-identified DICOM file, or the PNG.
    media_type : {"application/dicom", "image/png"}
    width_px, height_px : int
    pixel_spacing_mm : (float, float) or None
        DICOM ``[between rows, between columns]``, mm.
    removed_elements : tuple of str
        Keywords of the DICOM elements removed or replaced.
    """

    data: bytes
    media_type: StoredMediaType
    width_px: int
    height_px: int
    pixel_spacing_mm: tuple[float, float] | None
    removed_elements: tuple[str, ...]


def _looks_like_dicom(data: bytes) -> bool:
    return len(data) >= 132 and data[128:132] == b"DICM"


def _deidentified(dataset: Dataset, patient_ref: str) -> list[str]:
    """Remove the identifying elements at every depth; the keywords removed or replaced."""
    removed: set[str] = set()

    def strip(ds: Dataset, element: pydicom.DataElement) -> None:
        if element.keyword in DEIDENTIFIED_KEYWORDS:
            removed.add(element.keyword)
            del ds[element.tag]

    dataset.walk(strip)
    before = len(dataset)
    dataset.remove_private_tags()
    if len(dataset) != before:
        removed.add("private elements")
    for keyword in _REPLACED_UIDS:
        if keyword in dataset:
            removed.add(keyword)
            setattr(dataset, keyword, pydicom.uid.generate_uid())
    if "SOPInstanceUID" in dataset and dataset.file_meta is not None:
        dataset.file_meta.MediaStorageSOPInstanceUID = dataset.SOPInstanceUID
    # the preamble is free for any application's bytes (a TIFF header, a name): zeroed
    dataset.preamble = bytes(128)
    dataset.PatientName = patient_ref
    dataset.PatientID = patient_ref
    dataset.PatientIdentityRemoved = "YES"
    dataset.DeidentificationMethod = "DICOM PS3.15 Annex E basic profile (gsfixator)"
    return sorted(removed)


def _spacing(dataset: Dataset) -> tuple[float, float] | None:
    for keyword in ("PixelSpacing", "ImagerPixelSpacing"):
        value = dataset.get(keyword)
        if value is not None and len(value) == 2:
            row, column = float(value[0]), float(value[1])
            if np.isfinite(row) and np.isfinite(column) and row > 0 and column > 0:
                return row, column
    return None


def _dicom(data: bytes, patient_ref: str) -> StoredImage:
    try:
        return _read_dicom(data, patient_ref)
    except ImageRefused:
        raise
    except Exception as exc:  # an untrusted file: pydicom's parser raises many kinds
        raise ImageRefused(
            "not_an_image", "The file starts as DICOM but cannot be read as a DICOM image."
        ) from exc


def _read_dicom(data: bytes, patient_ref: str) -> StoredImage:
    try:
        dataset = pydicom.dcmread(io.BytesIO(data))
    except (InvalidDicomError, EOFError, ValueError, OSError) as exc:
        raise ImageRefused(
            "not_an_image", f"The file is not a readable DICOM file: {exc}."
        ) from exc
    if "PixelData" not in dataset:
        raise ImageRefused(
            "dicom_without_pixels",
            "The DICOM file holds no image (no Pixel Data element): send the radiograph's "
            "image object, not a report or a structured document.",
        )
    rows, columns = int(dataset.get("Rows", 0)), int(dataset.get("Columns", 0))
    if rows <= 0 or columns <= 0 or rows * columns > MAX_PIXELS:
        raise ImageRefused(
            "image_too_large",
            f"The image is {columns} x {rows} pixels; at most {MAX_PIXELS} pixels are accepted.",
        )
    _display_array(dataset)  # refuses pixel data this service cannot decode, before storing
    removed = _deidentified(dataset, patient_ref)
    out = io.BytesIO()
    dataset.save_as(out, enforce_file_format=True)
    return StoredImage(
        data=out.getvalue(),
        media_type="application/dicom",
        width_px=columns,
        height_px=rows,
        pixel_spacing_mm=_spacing(dataset),
        removed_elements=tuple(removed),
    )


def _picture(data: bytes) -> StoredImage:
    try:
        with Image.open(io.BytesIO(data)) as probe:
            if probe.format not in ("PNG", "JPEG"):
                raise ImageRefused(
                    "not_an_image", f"A {probe.format} image: send DICOM, PNG or JPEG."
                )
            width, height = probe.size
            if width * height > MAX_PIXELS:
                raise ImageRefused(
                    "image_too_large",
                    f"The image is {width} x {height} pixels; at most {MAX_PIXELS} pixels are "
                    "accepted.",
                )
            probe.load()
            picture = probe.convert("L" if probe.mode in ("1", "L", "I", "I;16", "P") else "RGB")
    except ImageRefused:
        raise
    # Pillow raises SyntaxError for a broken PNG chunk, and OSError for a truncated file.
    except (
        UnidentifiedImageError,
        OSError,
        ValueError,
        SyntaxError,
        Image.DecompressionBombError,
    ) as exc:
        raise ImageRefused(
            "not_an_image", "The file is not a DICOM, PNG or JPEG image this service can read."
        ) from exc
    out = io.BytesIO()
    picture.save(out, format="PNG")  # a new file: none of the upload's metadata
    return StoredImage(
        data=out.getvalue(),
        media_type="image/png",
        width_px=width,
        height_px=height,
        pixel_spacing_mm=None,
        removed_elements=(),
    )


def stored_image(data: bytes, patient_ref: str) -> StoredImage:
    """What to store of an upload (DICOM by its preamble, else PNG or JPEG).

    Raises
    ------
    ImageRefused
        ``not_an_image``, ``dicom_without_pixels`` or ``image_too_large``.
    """
    if _looks_like_dicom(data):
        return _dicom(data, patient_ref)
    return _picture(data)


def _display_array(dataset: Dataset) -> np.ndarray:
    """The first frame as 8-bit grey (or RGB), windowed as the file says."""
    try:
        pixels = dataset.pixel_array
    except Exception as exc:  # pydicom raises many kinds for undecodable pixel data
        raise ImageRefused(
            "not_an_image",
            "The DICOM file's pixel data cannot be decoded here (a compression this service "
            "does not read): export it uncompressed.",
        ) from exc
    if int(dataset.get("NumberOfFrames", 1) or 1) > 1:
        pixels = pixels[0]
    if pixels.ndim == 3:
        return np.asarray(pixels, dtype=np.uint8)
    grey = apply_voi_lut(apply_modality_lut(pixels, dataset), dataset).astype(np.float64)
    low, high = float(grey.min()), float(grey.max())
    scaled = (grey - low) / (high - low) if high > low else np.zeros_like(grey)
    if dataset.get("PhotometricInterpretation") == "MONOCHROME1":
        scaled = 1.0 - scaled
    return np.round(scaled * 255.0).astype(np.uint8)


def display_png(data: bytes, media_type: str) -> bytes:
    """The stored file as PNG for display: a PNG as stored, a DICOM file's first frame."""
    if media_type == "image/png":
        return data
    array = _display_array(pydicom.dcmread(io.BytesIO(data)))
    out = io.BytesIO()
    Image.fromarray(array).save(out, format="PNG")
    return out.getvalue()
