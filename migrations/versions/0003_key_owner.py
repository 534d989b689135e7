"""API keys get an owner, so that a rotated key still reads the plans of the key it replaces.

``api_keys.owner_id`` is NULL for a key created on its own (it owns itself) and the owner of
its predecessor for a key made by ``gsfixator keys rotate`` (or ``POST
/v1/keys/{id}/rotate``). An integration key reads the plans created by any key of its owner.
The trigger that lets an API key change only by being revoked now keeps ``owner_id`` too.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | Sequence[str] | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def _sqlite_trigger(owner: bool) -> str:
    keep_owner = " OR NEW.owner_id IS NOT OLD.owner_id" if owner else ""
    return f"""CREATE TRIGGER api_keys_only_revoke BEFORE UPDATE ON api_keys
        WHEN OLD.revoked_at IS NOT NULL OR NEW.revoked_at IS NULL
          OR NEW.id IS NOT OLD.id OR NEW.name IS NOT OLD.name OR NEW.role IS NOT OLD.role
          OR NEW.hash IS NOT OLD.hash OR NEW.created_at IS NOT OLD.created_at{keep_owner}
        BEGIN SELECT RAISE(ABORT, 'an API key can only be revoked, once'); END"""


def _postgresql_function(owner: bool) -> str:
    # IS DISTINCT FROM: owner_id may be NULL, where <> would be NULL and let the change pass
    keep_owner = " OR NEW.owner_id IS DISTINCT FROM OLD.owner_id" if owner else ""
    return f"""CREATE OR REPLACE FUNCTION api_keys_only_revoke() RETURNS trigger
       LANGUAGE plpgsql AS $$
       BEGIN
         IF TG_OP <> 'UPDATE' THEN
           RAISE EXCEPTION 'API keys are never deleted: revoke them';
         END IF;
         IF OLD.revoked_at IS NOT NULL OR NEW.revoked_at IS NULL
            OR NEW.id <> OLD.id OR NEW.name <> OLD.name OR NEW.role <> OLD.role
            OR NEW.hash <> OLD.hash OR NEW.created_at <> OLD.created_at{keep_owner} THEN
           RAISE EXCEPTION 'an API key can only be revoked, once';
         END IF;
         RETURN NEW;
       END $$"""


def _replace_trigger(owner: bool) -> None:
    dialect = op.get_bind().dialect.name
    if dialect == "sqlite":
        op.execute("DROP TRIGGER api_keys_only_revoke")
        op.execute(_sqlite_trigger(owner))
    elif dialect == "postgresql":
        op.execute(_postgresql_function(owner))


def upgrade() -> None:
    op.add_column("api_keys", sa.Column("owner_id", sa.String(length=16), nullable=True))
    _replace_trigger(owner=True)


def downgrade() -> None:
    # the SQLite trigger names owner_id: it goes before the column, and comes back without it
    if op.get_bind().dialect.name == "sqlite":
        op.execute("DROP TRIGGER api_keys_only_revoke")
    else:
        op.execute(_postgresql_function(owner=False))
    op.drop_column("api_keys", "owner_id")
    if op.get_bind().dialect.name == "sqlite":
        op.execute(_sqlite_trigger(owner=False))
