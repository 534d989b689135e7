"""The audit log: its chain, its entries of every action, tampering found by ``gsfixator audit verify``."""
