"""ORM models (SQLAlchemy 2 typed declarative). Plans and audit entries are insert-only.

Tables: ``plans`` (insert-only), ``checkups`` (insert-only: the strut readings found at a
check-up of a plan and what they showed), ``api_keys`` (only ``revoked_at`` may change, once;
a rotated key names its owner),
``idempotency_keys`` (a claim is completed once, then never changes), ``audit_log``
(insert-only, hash-chained), ``audit_chain_head`` (the one row naming the newest entry; its
row lock serialises appends on PostgreSQL) and ``web_sessions`` (sign-ins to the clinician's
pages, by the hash of their token; a row is only ended, once; migration 0004) and
``radiographs`` (insert-only: an uploaded image as stored, migration 0006) and
``radiograph_landmarks`` (insert-only: the landmarks placed on two of them, migration 0008).
Triggers of migrations 0002, 0004, 0006 and 0008 enforce all of this in the database itself.

The plan document is stored as JSON *text* (not JSONB, not a JSON column): the text is what the
API returned at creation and returns again, byte for byte, so keys keep their order and every
float its exact decimal form.
"""

from __future__ import annotations

from datetime import UTC, datetime

import sqlalchemy as sa
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from service.roles import ROLES

__all__ = [
    "NAMING_CONVENTION",
    "ApiKeyRow",
    "AuditHeadRow",
    "AuditRow",
    "Base",
    "CheckupRow",
    "IdempotencyRow",
    "PlanRow",
    "RadiographLandmarksRow",
    "RadiographRow",
    "UTCDateTime",
    "WebSessionRow",
]

#: Constraint names that are the same on every backend (Alembic batch mode on SQLite needs them).
NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class UTCDateTime(sa.types.TypeDecorator[datetime]):
    """A timezone-aware UTC instant on every backend.

    PostgreSQL stores ``timestamptz``; SQLite has no time zones, so the value is stored as UTC
    and given back with ``tzinfo=UTC``. Naive datetimes are refused rather than guessed at.
    """

    impl = sa.DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime: store timezone-aware UTC instants only")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    """Declarative base with a fixed naming convention."""

    metadata = sa.MetaData(naming_convention=NAMING_CONVENTION)


class PlanRow(Base):
    """One stored plan: the request as received and the plan document as returned."""

    __tablename__ = "plans"
    __table_args__ = (
        # Newest-first listing of one patient's plans (keyset pagination on created_at, id).
        sa.Index("ix_plans_patient_ref_created_at", "patient_ref", "created_at", "id"),
        sa.CheckConstraint("revision >= 1", name="revision_positive"),
    )

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    """UUID4 in canonical text form."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When the plan was computed, UTC, microseconds."""
    patient_ref: Mapped[str] = mapped_column(sa.String(128), nullable=False)
    """The hospital's reference of the patient (opaque to the service)."""
    parent_id: Mapped[str | None] = mapped_column(
        sa.String(36), sa.ForeignKey("plans.id", ondelete="RESTRICT"), index=True
    )
    """The plan this one revises, or ``None`` for a first plan."""
    revision: Mapped[int] = mapped_column(sa.Integer, nullable=False)
    """1 for a first plan, the parent's revision + 1 for a revision."""
    request_json: Mapped[str] = mapped_column(sa.Text, nullable=False)
    """The request body as received (UTF-8 JSON text)."""
    plan_json: Mapped[str] = mapped_column(sa.Text, nullable=False)
    """The whole plan document as the API returns it (JSON text)."""
    request_sha256: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Hex SHA-256 of ``request_json`` (UTF-8)."""
    software_version: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Version of the software that computed the plan."""
    created_by: Mapped[str | None] = mapped_column(sa.String(16))
    """Id of the API key that created the plan; ``None`` when created with GSFIXATOR_AUTH=off."""


_ROLE_CHECK = "role IN (" + ", ".join(f"'{role}'" for role in ROLES) + ")"


class ApiKeyRow(Base):
    """An API key: only the SHA-256 of the key is stored, never the key."""

    __tablename__ = "api_keys"
    __table_args__ = (sa.CheckConstraint(_ROLE_CHECK, name="role_known"),)

    id: Mapped[str] = mapped_column(sa.String(16), primary_key=True)
    """The key's public id (also the non-secret part of the key text)."""
    name: Mapped[str] = mapped_column(sa.String(128), nullable=False)
    """Who or what holds it, as the administrator named it."""
    role: Mapped[str] = mapped_column(sa.String(16), nullable=False)
    """One of :data:`service.roles.ROLES`."""
    hash: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Hex SHA-256 of the whole key text."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When it was created, UTC."""
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    """When it was revoked, UTC; ``None`` while it is valid."""
    owner_id: Mapped[str | None] = mapped_column(sa.String(16))
    """The key whose plans it reads as an integration key: ``None`` for a key that owns
    itself, its predecessor's owner for a key made by rotation (migration 0003)."""


class IdempotencyRow(Base):
    """An ``Idempotency-Key`` of one API key: claimed (in flight), then done (names its plan)."""

    __tablename__ = "idempotency_keys"
    __table_args__ = (
        sa.CheckConstraint("state IN ('in_flight', 'done')", name="state_known"),
        sa.CheckConstraint("(state = 'done') = (plan_id IS NOT NULL)", name="done_names_its_plan"),
    )

    api_key_id: Mapped[str] = mapped_column(sa.String(16), primary_key=True)
    """The API key the Idempotency-Key belongs to ('' with GSFIXATOR_AUTH=off)."""
    key: Mapped[str] = mapped_column(sa.String(255), primary_key=True)
    """The Idempotency-Key header as sent."""
    request_path: Mapped[str] = mapped_column(sa.String(512), nullable=False)
    """The path it was sent to (a key names one request: a plan or a revision)."""
    request_sha256: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Hex SHA-256 of the raw request body."""
    state: Mapped[str] = mapped_column(sa.String(16), nullable=False)
    """``in_flight`` while the plan is computed, ``done`` once it is stored."""
    plan_id: Mapped[str | None] = mapped_column(
        sa.String(36), sa.ForeignKey("plans.id", ondelete="RESTRICT")
    )
    """The stored plan (``done``), else ``None``."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When the key was (last) claimed, UTC: a claim older than the timeout may be taken over."""


class AuditRow(Base):
    """One entry of the audit chain: ``hash`` is the SHA-256 of the canonical entry, which
    includes ``prev_hash``, the hash of the entry before (:mod:`service.audit.service`)."""

    __tablename__ = "audit_log"

    seq: Mapped[int] = mapped_column(sa.Integer, primary_key=True, autoincrement=False)
    """Position in the chain, 1, 2, 3, ... without gaps."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When it was appended, UTC, microseconds."""
    request_id: Mapped[str | None] = mapped_column(sa.String(128))
    """The X-Request-ID of the HTTP request (``None`` for the command line)."""
    api_key_id: Mapped[str | None] = mapped_column(sa.String(16))
    """The key that made the request (``None``: no known key, the command line, or auth off)."""
    action: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """What was asked, e.g. ``plan.create``, ``plan.read``, ``schedule.read``, ``key.revoke``."""
    status: Mapped[int | None] = mapped_column(sa.Integer)
    """The HTTP status answered (``None`` for the command line)."""
    plan_id: Mapped[str | None] = mapped_column(sa.String(64), index=True)
    """The plan concerned (as named in the request, for a refused one)."""
    subject_key_id: Mapped[str | None] = mapped_column(sa.String(16))
    """The key created or revoked, for ``key.*`` actions."""
    request_sha256: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """HMAC-SHA256 of the canonical request under the server's secret
    (:func:`service.auth.canonical.canonical_request`); plain SHA-256 before revision 0006."""
    document_sha256: Mapped[str | None] = mapped_column(sa.String(64))
    """Hex SHA-256 of the plan document stored (plan creation) or served."""
    software_version: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Version of the software that appended it."""
    prev_hash: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """``hash`` of the entry before (64 zeros for the first)."""
    hash: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Hex SHA-256 of this entry in canonical JSON (prev_hash included)."""
    refusals: Mapped[int | None] = mapped_column(sa.Integer)
    """How many refused requests this entry stands for (refusals are written once a minute
    per client address); ``None`` for every other entry."""
    client_request_id: Mapped[str | None] = mapped_column(sa.String(128))
    """The X-Request-ID the client sent, if any (``request_id`` is the server's own)."""


class AuditHeadRow(Base):
    """The newest entry of the chain (one row, id 1). Appends lock it (``SELECT ... FOR
    UPDATE``), so concurrent writers take their turns and the chain never forks."""

    __tablename__ = "audit_chain_head"
    __table_args__ = (sa.CheckConstraint("id = 1", name="single_row"),)

    id: Mapped[int] = mapped_column(sa.Integer, primary_key=True, autoincrement=False)
    """Always 1."""
    last_seq: Mapped[int] = mapped_column(sa.Integer, nullable=False)
    """``seq`` of the newest entry (0: empty chain)."""
    last_hash: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """``hash`` of the newest entry (64 zeros: empty chain)."""


class CheckupRow(Base):
    """One check-up of a plan: the readings found and the report answered (insert-only)."""

    __tablename__ = "checkups"
    __table_args__ = (
        sa.Index("ix_checkups_plan_id_created_at", "plan_id", "created_at", "id"),
        sa.CheckConstraint("day >= 0", name="day_not_negative"),
    )

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    """UUID4 in canonical text form."""
    plan_id: Mapped[str] = mapped_column(
        sa.String(36), sa.ForeignKey("plans.id", ondelete="RESTRICT"), nullable=False
    )
    """The plan checked."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When the check-up was recorded, UTC."""
    day: Mapped[int] = mapped_column(sa.Integer, nullable=False)
    """The plan's day of the check-up (0: before day 1)."""
    request_json: Mapped[str] = mapped_column(sa.Text, nullable=False)
    """The check-up as posted (JSON text)."""
    checkup_json: Mapped[str] = mapped_column(sa.Text, nullable=False)
    """The check-up report as answered (JSON text)."""
    created_by: Mapped[str | None] = mapped_column(sa.String(16))
    """Id of the API key that posted it (``None`` with GSFIXATOR_AUTH=off)."""


class WebSessionRow(Base):
    """A sign-in to the clinician's pages (:mod:`service.sessions.service`): the session cookie
    holds a random token, this row only its SHA-256."""

    __tablename__ = "web_sessions"
    __table_args__ = (sa.Index("ix_web_sessions_expires_at", "expires_at"),)

    token_sha256: Mapped[str] = mapped_column(sa.String(64), primary_key=True)
    """Hex SHA-256 of the session token (the token itself is stored nowhere)."""
    api_key_id: Mapped[str] = mapped_column(
        sa.String(16),
        sa.ForeignKey("api_keys.id", ondelete="RESTRICT"),
        nullable=False,
        index=True,
    )
    """The API key signed in with: the session dies with it (revoked keys are refused)."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When the key signed in, UTC."""
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """``created_at`` plus GSFIXATOR_SESSION_HOURS, UTC."""
    ended_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    """When it was signed out, UTC; ``None`` while it may still be used."""


class RadiographRow(Base):
    """One stored radiograph (insert-only, migration 0006): the file as stored (a DICOM file
    de-identified, or a PNG), its description as answered, and who stored it."""

    __tablename__ = "radiographs"
    __table_args__ = (
        sa.Index("ix_radiographs_patient_ref_created_at", "patient_ref", "created_at", "id"),
        sa.CheckConstraint("view IN ('ap', 'lateral')", name="view_known"),
    )

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    """UUID4 in canonical text form."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When it was stored, UTC."""
    patient_ref: Mapped[str] = mapped_column(sa.String(128), nullable=False)
    """The patient reference it was stored under."""
    view: Mapped[str] = mapped_column(sa.String(16), nullable=False)
    """``ap`` or ``lateral``."""
    media_type: Mapped[str] = mapped_column(sa.String(32), nullable=False)
    """``application/dicom`` or ``image/png``."""
    data: Mapped[bytes] = mapped_column(sa.LargeBinary, nullable=False)
    """The file as stored."""
    sha256: Mapped[str] = mapped_column(sa.String(64), nullable=False)
    """Hex SHA-256 of ``data``."""
    radiograph_json: Mapped[str] = mapped_column(sa.Text, nullable=False)
    """Its description as answered (JSON text)."""
    created_by: Mapped[str | None] = mapped_column(sa.String(16))
    """Id of the API key that stored it (``None`` with GSFIXATOR_AUTH=off)."""


class RadiographLandmarksRow(Base):
    """One stored landmark set (insert-only, migration 0008): the landmarks placed on an AP
    and a lateral radiograph and what they gave, as answered, and who stored it."""

    __tablename__ = "radiograph_landmarks"
    __table_args__ = (
        sa.Index(
            "ix_radiograph_landmarks_patient_ref_created_at", "patient_ref", "created_at", "id"
        ),
    )

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    """UUID4 in canonical text form."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), nullable=False)
    """When it was stored, UTC."""
    patient_ref: Mapped[str] = mapped_column(sa.String(128), nullable=False)
    """The patient reference of its two radiographs."""
    ap_radiograph_id: Mapped[str] = mapped_column(
        sa.String(36), sa.ForeignKey("radiographs.id", ondelete="RESTRICT"), nullable=False
    )
    """The AP radiograph the AP landmarks were placed on."""
    lateral_radiograph_id: Mapped[str] = mapped_column(
        sa.String(36), sa.ForeignKey("radiographs.id", ondelete="RESTRICT"), nullable=False
    )
    """The lateral radiograph the lateral landmarks were placed on."""
    landmarks_json: Mapped[str] = mapped_column(sa.Text, nullable=False)
    """The set as answered (JSON text)."""
    created_by: Mapped[str | None] = mapped_column(sa.String(16))
    """Id of the API key that stored it (``None`` with GSFIXATOR_AUTH=off)."""
