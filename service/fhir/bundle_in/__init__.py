"""A FHIR R4B Bundle of measurements, frame and correction options read as a plan request
(:func:`service.fhir.bundle_in.request.plan_request_from_bundle`)."""
