"""The ``gsfixator`` command: ``plan``, ``serve``, ``migrate``, ``keys``, ``audit``.

``gsfixator plan FILE.json`` (``-`` for standard input) prints the plan the API would return,
without storing it (no ``id``, no ``created_at``). Bad input exits 2 with the API's problem
body on standard error; an unexpected failure exits 1 with the API's 500 body. Never a
traceback (set ``GSFIXATOR_LOG_LEVEL=debug`` to log one).

``gsfixator keys create --role R --name N`` prints the new API key once, as the last line of
its output (``KEY=$(gsfixator keys create ... | tail -n 1)``); ``keys list`` shows every key
(never a secret); ``keys revoke ID`` revokes one. ``gsfixator audit verify`` walks the audit
chain and the plans: exit 0 and the counts, or exit 1 naming the first entry that does not
match. Invalid settings (e.g. ``GSFIXATOR_AUTH=off`` with ``GSFIXATOR_ENV=production``) exit 2
before anything starts.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from gsfixator_core.errors import FixatorError
from service import __version__
from service import logging as service_logging
from service.body_checks import BodyProblem, parse_json
from service.problems import fixator_problem, internal_problem, validation_problem
from service.roles import ROLES
from service.schemas import PlanDraft, plan_request
from service.settings import Settings, check_production_catalogue

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILURE", "main", "plan_from_bytes"]

logger = logging.getLogger("service.cli")

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 1
EXIT_BROKEN_PIPE = 128 + 13  # SIGPIPE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (141, as a shell reports SIGPIPE, when
    the reader of its output went away, e.g. ``gsfixator plan - | head``)."""
    try:
        status = _main(argv)
        sys.stdout.flush()
    except BrokenPipeError:
        # Nothing more can be written; stop Python's flush at exit from failing too.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    return status


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    try:
        settings = Settings()
    except ValidationError as exc:
        doing = "refusing to start" if args.command == "serve" else "invalid settings"
        for error in exc.errors():
            where = ".".join(str(part) for part in error["loc"]) or "settings"
            print(f"gsfixator {args.command}: {doing}: {where}: {error['msg']}", file=sys.stderr)
        return EXIT_BAD_INPUT
    service_logging.configure(settings)
    if args.command == "plan":
        return _plan(args.file, settings)
    if args.command in ("serve", "plan"):
        try:
            check_production_catalogue(settings)
        except ValueError as exc:
            print(f"gsfixator {args.command}: refusing to start: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.command == "serve":
        return _serve(args.host, args.port, args.workers or settings.workers, settings)
    if args.command in ("keys", "audit"):
        from service.cli import admin

        return admin.run(args, settings)
    return _migrate(settings)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gsfixator", description="Correction plans for hexapod external fixators."
    )
    parser.add_argument("--version", action="version", version=f"gsfixator {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    plan = commands.add_parser(
        "plan", help="compute a plan from a request file and print it (nothing is stored)"
    )
    plan.add_argument("file", help="the plan request (JSON), or - for standard input")
    serve = commands.add_parser("serve", help="run the HTTP service (uvicorn)")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (127.0.0.1)")
    serve.add_argument("--port", type=_port, default=8000, help="port to bind (8000)")
    serve.add_argument(
        "--workers",
        type=_workers,
        default=None,
        help="processes to start (default GSFIXATOR_WORKERS, 1; one per core serves the most)",
    )
    commands.add_parser("migrate", help="migrate the database to the newest schema")
    keys = commands.add_parser("keys", help="create, list and revoke API keys")
    key_commands = keys.add_subparsers(dest="keys_command", required=True, metavar="ACTION")
    create = key_commands.add_parser(
        "create", help="create a key and print it (once, as the last line)"
    )
    create.add_argument("--role", required=True, choices=ROLES)
    create.add_argument("--name", required=True, help="who or what will hold it")
    key_commands.add_parser("list", help="list every key (never its secret)")
    rotate = key_commands.add_parser(
        "rotate",
        help="make a successor of a key (same role, name and plans) and print it (once, as "
        "the last line); the old key stays valid until revoked",
    )
    rotate.add_argument("key_id", help="the key's id (as `keys list` shows it)")
    rotate.add_argument(
        "--even-if-revoked",
        action="store_true",
        help="rotate a revoked key too (an owner's plans reached again after an emergency "
        "revocation; the API and the pages refuse it)",
    )
    revoke = key_commands.add_parser("revoke", help="revoke a key, at once and for good")
    revoke.add_argument("key_id", help="the key's id (as `keys list` shows it)")
    audit = commands.add_parser("audit", help="check the audit log")
    audit_commands = audit.add_subparsers(dest="audit_command", required=True, metavar="ACTION")
    audit_commands.add_parser(
        "verify", help="walk the chain and the plans; name the first entry that does not match"
    )
    return parser


def _workers(text: str) -> int:
    try:
        workers = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of processes: {text!r}") from None
    if not 1 <= workers <= 64:
        raise argparse.ArgumentTypeError(f"between 1 and 64 processes, not {workers}")
    return workers


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"not a port number: {port}")
    return port


def _plan(path: str, settings: Settings) -> int:
    try:
        raw = sys.stdin.buffer.read() if path == "-" else Path(path).read_bytes()
    except OSError as exc:
        print(f"gsfixator plan: cannot read {path}: {exc.strerror}", file=sys.stderr)
        return EXIT_BAD_INPUT
    status, body = plan_from_bytes(raw, settings)
    if status >= 400:
        print(json.dumps(body, indent=2, ensure_ascii=False), file=sys.stderr)
        return EXIT_FAILURE if status >= 500 else EXIT_BAD_INPUT
    print(json.dumps(body, indent=2, ensure_ascii=False))
    return 0


def plan_from_bytes(raw: bytes, settings: Settings) -> tuple[int, dict[str, Any]]:
    """``(200, plan draft)`` for a request body, or ``(status, problem)`` as the API answers."""
    try:
        data = parse_json(raw)
    except BodyProblem as refused:
        return int(refused.body["status"]), refused.body
    try:
        request = plan_request(data)
    except ValidationError as exc:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]
        return 422, validation_problem(errors, max_steps=settings.max_steps)
    # Imported here, so that `migrate` and `keys` run without loading the planning (scipy).
    from service.plans import service as planning
    from service.plans.store import set_parts

    try:
        content = planning.checked_plan_content(planning.plan_content, request, settings)
        draft = PlanDraft.model_validate(
            {
                **set_parts(content),
                "parent_id": None,
                "revision": 1,
                "software_version": __version__,
            }
        )
    except FixatorError as exc:
        return 422, fixator_problem(exc)
    except Exception:
        logger.debug("unexpected failure while planning", exc_info=True)
        return 500, internal_problem()
    return 200, draft.model_dump(mode="json", exclude_unset=True)


def _serve(host: str, port: int, workers: int, settings: Settings) -> int:
    import uvicorn

    from gsfixator_core.kernels import warm_up

    warm_up()  # compiled once here, so the workers load the kernels from the disk cache

    uvicorn.run(
        "service.app:create_app",
        factory=True,
        host=host,
        port=port,
        log_level=settings.log_level,
        workers=workers,
        log_config=None,  # service.logging configured the handlers (JSON in production)
        access_log=False,  # its lines hold raw paths and queries; service.access replaces it
        # idle connections are closed; a body sent too slowly is answered 408 by the app
        # (service.middleware.BodyTimeoutMiddleware: h11 itself has no read timeout)
        timeout_keep_alive=settings.keep_alive_timeout_s,
        # headers sent too slowly: at most this many bytes buffered before they end
        h11_max_incomplete_event_size=16 * 1024,
    )
    return 0


def _migrate(settings: Settings) -> int:
    from sqlalchemy.exc import SQLAlchemyError

    from service.db.migrate import upgrade

    try:
        upgrade(settings.database_url)
    except SQLAlchemyError as exc:
        print(f"gsfixator migrate: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    from gsfixator_core.kernels import warm_up

    warm_up()  # the install's first start compiles the core's kernels here, not in a request
    print("gsfixator migrate: the database is at the newest schema", file=sys.stderr)
    return 0
