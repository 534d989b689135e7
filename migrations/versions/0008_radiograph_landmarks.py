"""Radiograph landmarks: the landmarks placed on an AP and a lateral radiograph, stored
insert-only with what they gave, so that a plan (and its revisions) names them.

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-23
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | Sequence[str] | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_SQLITE_TRIGGERS = (
    """CREATE TRIGGER radiograph_landmarks_insert_only_update
       BEFORE UPDATE ON radiograph_landmarks
       BEGIN SELECT RAISE(ABORT, 'radiograph landmarks are insert-only'); END""",
    """CREATE TRIGGER radiograph_landmarks_insert_only_delete
       BEFORE DELETE ON radiograph_landmarks
       BEGIN SELECT RAISE(ABORT, 'radiograph landmarks are insert-only'); END""",
)
_POSTGRESQL_TRIGGER = (
    """CREATE FUNCTION radiograph_landmarks_insert_only() RETURNS trigger LANGUAGE plpgsql AS $$
       BEGIN RAISE EXCEPTION 'radiograph landmarks are insert-only'; END $$""",
    """CREATE TRIGGER radiograph_landmarks_insert_only
       BEFORE UPDATE OR DELETE ON radiograph_landmarks
       FOR EACH ROW EXECUTE FUNCTION radiograph_landmarks_insert_only()""",
)


def upgrade() -> None:
    op.create_table(
        "radiograph_landmarks",
        sa.Column("id", sa.String(length=36), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("patient_ref", sa.String(length=128), nullable=False),
        sa.Column("ap_radiograph_id", sa.String(length=36), nullable=False),
        sa.Column("lateral_radiograph_id", sa.String(length=36), nullable=False),
        sa.Column("landmarks_json", sa.Text(), nullable=False),
        sa.Column("created_by", sa.String(length=16), nullable=True),
        sa.ForeignKeyConstraint(
            ["ap_radiograph_id"],
            ["radiographs.id"],
            name=op.f("fk_radiograph_landmarks_ap_radiograph_id_radiographs"),
            ondelete="RESTRICT",
        ),
        sa.ForeignKeyConstraint(
            ["lateral_radiograph_id"],
            ["radiographs.id"],
            name=op.f("fk_radiograph_landmarks_lateral_radiograph_id_radiographs"),
            ondelete="RESTRICT",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_radiograph_landmarks")),
    )
    op.create_index(
        "ix_radiograph_landmarks_patient_ref_created_at",
        "radiograph_landmarks",
        ["patient_ref", "created_at", "id"],
    )
    statements = {"sqlite": _SQLITE_TRIGGERS, "postgresql": _POSTGRESQL_TRIGGER}
    for statement in statements.get(op.get_bind().dialect.name, ()):
        op.execute(statement)


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute(
            "DROP TRIGGER IF EXISTS radiograph_landmarks_insert_only ON radiograph_landmarks"
        )
        op.execute("DROP FUNCTION IF EXISTS radiograph_landmarks_insert_only()")
    op.drop_index(
        "ix_radiograph_landmarks_patient_ref_created_at", table_name="radiograph_landmarks"
    )
    op.drop_table("radiograph_landmarks")
