"""The audit log: its chain, the entries of every action, and the tampering that
``gsfixator audit verify`` finds."""
