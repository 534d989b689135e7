"""Audit entries: how many refusals an entry stands for, and the client's own request id.

* ``audit_log.refusals``: refused requests (401, 403, 429) of one client address are written
  once per minute, the entry counting how many it stands for; ``NULL`` on every other entry.
* ``audit_log.client_request_id``: the ``X-Request-ID`` the client sent, kept beside the
  server's own ``request_id`` (which the server now always draws itself).

Both are nullable and covered by an entry's hash only when set, so every entry appended before
this revision hashes as it did.

Revision ID: 0006
Revises: 0005
Create Date: 2027-01-20
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | Sequence[str] | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("audit_log", sa.Column("refusals", sa.Integer(), nullable=True))
    op.add_column("audit_log", sa.Column("client_request_id", sa.String(128), nullable=True))


def downgrade() -> None:
    # ALTER TABLE ... DROP COLUMN (SQLite 3.35+): no table copy, so the triggers stay
    op.drop_column("audit_log", "client_request_id")
    op.drop_column("audit_log", "refusals")
