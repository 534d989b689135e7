"""A stored plan as a FHIR R4B Bundle (type ``collection``), built with the fhir.resources models.

The Bundle holds (docs/fhir.md has the mapping element by element):

- the plan request, as :func:`request_bundle` writes it: a ``ServiceRequest`` (correction
  options), one ``Observation`` per measurement and one for the mounting case, and the frame as
  ``Device`` resources (the frame, its two rings);
- a ``CarePlan``: one activity per step (step 0 = the settings at mounting, then each
  adjustment with its date and six strut readings), one per strut exchange, warnings as notes;
- a ``Device`` per strut (its size at mounting) and one for the planning software;
- a ``Provenance``: plan id, software version, the API key that asked, the SHA-256 of the
  stored plan document.

Every ``fullUrl`` is a ``urn:uuid:`` derived from the plan id (the CarePlan's is the plan id
itself), so the same plan always gives the same Bundle, and references between entries are
those URNs."""
