"""Insert-only storage of radiographs (the file as stored and its description as answered) and
of the landmark sets placed on them (the set as answered)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.db.models import RadiographLandmarksRow, RadiographRow
from service.radiographs.schemas import LandmarkSetOut, RadiographOut

__all__ = ["LandmarkSetRepository", "RadiographRepository", "StoredRadiograph"]

_INSERT: Final = sa.insert(cast(sa.Table, RadiographRow.__table__))
_INSERT_SET: Final = sa.insert(cast(sa.Table, RadiographLandmarksRow.__table__))


@dataclass(frozen=True)
class StoredRadiograph:
    """A radiograph's row: its description (JSON text), who stored it, and its file."""

    radiograph_json: str
    created_by: str | None
    media_type: str
    data: bytes


class RadiographRepository:
    """The stored radiographs, in one session."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def insert(self, radiograph: RadiographOut, *, data: bytes, created_by: str | None) -> str:
        """Add a radiograph to the session's current (write) transaction; its stored text."""
        text = radiograph.model_dump_json()
        self._session.execute(
            _INSERT,
            {
                "id": radiograph.id,
                "created_at": radiograph.created_at,
                "patient_ref": radiograph.patient_ref,
                "view": radiograph.view,
                "media_type": radiograph.media_type,
                "data": data,
                "sha256": radiograph.sha256,
                "radiograph_json": text,
                "created_by": created_by,
            },
        )
        return text

    def description(self, radiograph_id: str) -> tuple[str, str | None] | None:
        """``(description JSON text, created_by)`` of a radiograph, or ``None``."""
        with self._session.begin():
            row = self._session.execute(
                sa.select(RadiographRow.radiograph_json, RadiographRow.created_by).where(
                    RadiographRow.id == radiograph_id
                )
            ).one_or_none()
        return None if row is None else (row[0], row[1])

    def get(self, radiograph_id: str) -> StoredRadiograph | None:
        """A radiograph with its file, or ``None``."""
        with self._session.begin():
            row = self._session.execute(
                sa.select(
                    RadiographRow.radiograph_json,
                    RadiographRow.created_by,
                    RadiographRow.media_type,
                    RadiographRow.data,
                ).where(RadiographRow.id == radiograph_id)
            ).one_or_none()
        return None if row is None else StoredRadiograph(row[0], row[1], row[2], row[3])


class LandmarkSetRepository:
    """The stored landmark sets, in one session."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def insert(self, landmark_set: LandmarkSetOut, *, created_by: str | None) -> str:
        """Add a landmark set to the session's current (write) transaction; its stored text."""
        text = landmark_set.model_dump_json(exclude_none=True)
        ap, lateral = landmark_set.landmarks.ap, landmark_set.landmarks.lateral
        self._session.execute(
            _INSERT_SET,
            {
                "id": landmark_set.id,
                "created_at": landmark_set.created_at,
                "patient_ref": landmark_set.patient_ref,
                "ap_radiograph_id": ap.radiograph_id,
                "lateral_radiograph_id": lateral.radiograph_id,
                "landmarks_json": text,
                "created_by": created_by,
            },
        )
        return text

    def get(self, set_id: str) -> tuple[str, str | None] | None:
        """``(the set's JSON text, created_by)``, or ``None``."""
        with self._session.begin():
            row = self._session.execute(
                sa.select(
                    RadiographLandmarksRow.landmarks_json, RadiographLandmarksRow.created_by
                ).where(RadiographLandmarksRow.id == set_id)
            ).one_or_none()
        return None if row is None else (row[0], row[1])
