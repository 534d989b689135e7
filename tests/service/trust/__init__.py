"""Who asks: API keys, roles, the principal, the credentials gate and its refusals."""
