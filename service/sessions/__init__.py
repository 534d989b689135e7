"""Web sign-in sessions: a clinician's key exchanged for a session cookie
(:mod:`service.sessions.service`), stored in ``web_sessions``
(:mod:`service.sessions.repository`)."""
