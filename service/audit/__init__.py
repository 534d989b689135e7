"""The audit log: its chain of entries (:mod:`service.audit.service`, the rules;
:mod:`service.audit.repository`, the SQL), its API route, and ``gsfixator audit verify``."""
