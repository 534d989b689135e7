"""API keys: made, rotated, revoked and listed (:mod:`service.keys.service`), stored
(:mod:`service.keys.repository`) and served at ``/v1/keys``."""
