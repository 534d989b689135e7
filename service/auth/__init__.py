"""Authentication: who is asking (the principal, the key a credential names, the request's
origin), the route dependencies that admit roles, the canonical hashes and the rate counters.

Every resource's routes use it, so it imports none of them: the gate that looks keys up and
records refusals, which needs the keys and the audit log, is :mod:`service.trust`.
"""
