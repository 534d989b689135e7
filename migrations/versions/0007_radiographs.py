"""Radiographs: the AP and lateral images a plan is measured on, stored insert-only.

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-23
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | Sequence[str] | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_SQLITE_TRIGGERS = (
    """CREATE TRIGGER radiographs_insert_only_update BEFORE UPDATE ON radiographs
       BEGIN SELECT RAISE(ABORT, 'radiographs are insert-only'); END""",
    """CREATE TRIGGER radiographs_insert_only_delete BEFORE DELETE ON radiographs
       BEGIN SELECT RAISE(ABORT, 'radiographs are insert-only'); END""",
)
_POSTGRESQL_TRIGGER = (
    """CREATE FUNCTION radiographs_insert_only() RETURNS trigger LANGUAGE plpgsql AS $$
       BEGIN RAISE EXCEPTION 'radiographs are insert-only'; END $$""",
    """CREATE TRIGGER radiographs_insert_only BEFORE UPDATE OR DELETE ON radiographs
       FOR EACH ROW EXECUTE FUNCTION radiographs_insert_only()""",
)


def upgrade() -> None:
    op.create_table(
        "radiographs",
        sa.Column("id", sa.String(length=36), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("patient_ref", sa.String(length=128), nullable=False),
        sa.Column("view", sa.String(length=16), nullable=False),
        sa.Column("media_type", sa.String(length=32), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("radiograph_json", sa.Text(), nullable=False),
        sa.Column("created_by", sa.String(length=16), nullable=True),
        sa.CheckConstraint("view IN ('ap', 'lateral')", name=op.f("ck_radiographs_view_known")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_radiographs")),
    )
    op.create_index(
        "ix_radiographs_patient_ref_created_at",
        "radiographs",
        ["patient_ref", "created_at", "id"],
    )
    statements = {"sqlite": _SQLITE_TRIGGERS, "postgresql": _POSTGRESQL_TRIGGER}
    for statement in statements.get(op.get_bind().dialect.name, ()):
        op.execute(statement)


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute("DROP TRIGGER IF EXISTS radiographs_insert_only ON radiographs")
        op.execute("DROP FUNCTION IF EXISTS radiographs_insert_only()")
    op.drop_index("ix_radiographs_patient_ref_created_at", table_name="radiographs")
    op.drop_table("radiographs")
