"""The HL7 FHIR R4B form of plans and plan requests (docs/fhir.md).

- :func:`plan_bundle`: a stored plan as a Bundle (CarePlan, ServiceRequest, Observations,
  Devices, Provenance);
- :func:`plan_request_from_bundle`: a Bundle of measurements, frame and correction options as
  a plan request; refusals raise :class:`FhirInputError` with a FHIRPath-style pointer.
"""

from typing import Final

from service.fhir.bundle_in.request import plan_request_from_bundle
from service.fhir.bundle_out.plan import plan_bundle
from service.fhir.bundle_out.request import request_bundle
from service.fhir.errors import FhirInputError

#: Media type of FHIR JSON; R4B is FHIR version 4.3.
FHIR_JSON: Final = "application/fhir+json"
FHIR_JSON_R4B: Final = "application/fhir+json; fhirVersion=4.3"

__all__ = [
    "FHIR_JSON",
    "FHIR_JSON_R4B",
    "FhirInputError",
    "plan_bundle",
    "plan_request_from_bundle",
    "request_bundle",
]
