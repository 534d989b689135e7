"""The gate every API request passes: its key checked before its body is read
(:mod:`service.trust.credentials`), and every refusal recorded in the audit log
(:mod:`service.trust.refusals`). It sits above the keys and the audit log it uses."""
