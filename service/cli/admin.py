"""``gsfixator keys create|list|rotate|revoke`` and ``gsfixator audit verify``
(see :mod:`service.cli.commands`).

They work on the database of the settings (migrated: ``gsfixator migrate`` first). Key changes
are appended to the audit log like the API's, with no key id (the command line has none) and
the SHA-256 of the canonical command as the request hash.
"""

from __future__ import annotations

import argparse
import sys
from datetime import datetime

from sqlalchemy.exc import SQLAlchemyError

from service.audit import service as audit
from service.audit import verification
from service.db.engine import Database
from service.keys import service as keys
from service.roles import Role
from service.settings import Settings

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILURE", "run"]

EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2


def run(args: argparse.Namespace, settings: Settings) -> int:
    """Run ``keys ...`` or ``audit ...``; returns the exit status."""
    database = Database.connect(settings.database_url, pool_size=1)
    try:
        if args.command == "audit":
            return _verify(database)
        if args.keys_command == "create":
            return _create(database, args.role, args.name)
        if args.keys_command == "list":
            return _list(database)
        if args.keys_command == "rotate":
            return _rotate(database, args.key_id, even_if_revoked=args.even_if_revoked)
        return _revoke(database, args.key_id)
    except SQLAlchemyError as exc:
        reason = (str(getattr(exc, "orig", None) or exc).splitlines() or [""])[0]
        print(
            f"gsfixator {args.command}: {type(exc).__name__}: {reason} "
            "(is the database reachable and migrated? `gsfixator migrate`)",
            file=sys.stderr,
        )
        return EXIT_FAILURE
    finally:
        database.dispose()


def _when(moment: datetime | None) -> str:
    return "-" if moment is None else moment.isoformat(timespec="seconds")


def _create(database: Database, role: Role, name: str) -> int:
    try:
        name = keys.check_name(name)
    except ValueError as exc:
        print(f"gsfixator keys create: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    origin = audit.Origin.of_command({"command": "keys create", "role": role, "name": name})
    with database.sessions() as session:
        new = keys.create(session, role=role, name=name, origin=origin)
    print(f"created API key {new.record.id} (role {role}, name {name!r}).")
    print("It is shown this once and stored only as a hash; send it as Authorization: Bearer:")
    print(new.text)
    return 0


def _list(database: Database) -> int:
    with database.sessions() as session:
        records = keys.list_keys(session)
    print(f"{'id':<12}  {'role':<11}  {'owner':<12}  {'created':<25}  {'revoked':<25}  name")
    for record in records:
        print(
            f"{record.id:<12}  {record.role:<11}  {record.owner_id:<12}  "
            f"{_when(record.created_at):<25}  {_when(record.revoked_at):<25}  {record.name}"
        )
    return 0


def _rotate(database: Database, key_id: str, *, even_if_revoked: bool) -> int:
    origin = audit.Origin.of_command({"command": "keys rotate", "key_id": key_id})
    with database.sessions() as session:
        try:
            new = keys.rotate(session, key_id, origin=origin, even_if_revoked=even_if_revoked)
        except keys.RevokedKeyError:
            print(
                f"gsfixator keys rotate: API key {key_id} is revoked; its successor would read "
                "its owner's plans: pass --even-if-revoked to make one all the same",
                file=sys.stderr,
            )
            return EXIT_FAILURE
    if new is None:
        print(f"gsfixator keys rotate: there is no API key with id {key_id!r}", file=sys.stderr)
        return EXIT_FAILURE
    record = new.record
    print(
        f"created API key {record.id} to replace {key_id} (role {record.role}, name "
        f"{record.name!r}, reads the plans of owner {record.owner_id}); {key_id} stays valid "
        f"until `gsfixator keys revoke {key_id}`."
    )
    print("It is shown this once and stored only as a hash; send it as Authorization: Bearer:")
    print(new.text)
    return 0


def _revoke(database: Database, key_id: str) -> int:
    origin = audit.Origin.of_command({"command": "keys revoke", "key_id": key_id})
    with database.sessions() as session:
        record = keys.revoke(session, key_id, origin=origin)
    if record is None:
        print(f"gsfixator keys revoke: there is no API key with id {key_id!r}", file=sys.stderr)
        return EXIT_FAILURE
    print(f"API key {record.id} ({record.name!r}) is revoked since {_when(record.revoked_at)}.")
    return 0


def _verify(database: Database) -> int:
    with database.sessions() as session:
        outcome = verification.verify(session)
    if outcome.problem is not None:
        where = "" if outcome.seq is None else f" at entry {outcome.seq}"
        print(
            f"gsfixator audit verify: the audit chain is broken{where}: {outcome.problem} "
            f"({outcome.entries} entries before it verified)",
            file=sys.stderr,
        )
        return EXIT_FAILURE
    print(
        f"gsfixator audit verify: {outcome.entries} audit entries and {outcome.plans} plans "
        "verified; the chain is intact"
    )
    return 0
