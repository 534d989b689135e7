"""The application factory: ``create_app(settings)``.

The lifespan creates the engine and session factory and keeps them in ``app.state`` (no
globals); it never migrates: ``gsfixator migrate`` is its own step, and ``/readyz`` says 503
until it has run.

Every route but ``/livez`` and ``/readyz`` needs an API key of the roles it declares
(:func:`service.auth.dependencies.require_roles`), checked before its body is read
(:class:`service.trust.credentials.CredentialsMiddleware`); a route that declares none admits
no key at all (:func:`service.auth.dependencies.deny_undeclared`). Refused requests are appended to
the audit log (:mod:`service.trust.refusals`).
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import anyio
import anyio.to_thread
from fastapi import Depends, FastAPI
from fastapi.openapi.utils import get_openapi

from gsfixator_core import kernels
from service import __version__, docs_assets, health, problems
from service.audit import routes as audit_routes
from service.auth import dependencies as auth
from service.auth.limits import WindowCounter
from service.body_checks import JsonBodyMiddleware
from service.db.engine import Database
from service.db.migrate import script_head
from service.fhir.edge import FhirBodyMiddleware
from service.keys import routes as key_routes
from service.kinematics import routes as kinematics_routes
from service.logging import configure_once, quiet_uvicorn_access
from service.middleware import (
    AccessLogMiddleware,
    BodyLimitMiddleware,
    BodyTimeoutMiddleware,
    RequestIdMiddleware,
    SecurityHeadersMiddleware,
)
from service.plans import routes as plan_routes
from service.plans.capacity import PlanningSlotMiddleware, PlanningSlots
from service.plans.checkups import routes as checkup_routes
from service.prescriptions import routes as prescription_routes
from service.prescriptions.cache import RenderedCache
from service.radiographs import routes as radiograph_routes
from service.settings import Settings, check_production_catalogue
from service.threads import SIDE_THREADS
from service.trust import refusals
from service.trust.credentials import CredentialsMiddleware
from service.web import install as install_pages
from service.web import radiograph_pages

__all__ = ["create_app"]

_DESCRIPTION = """\
Correction plans for hexapod (Gough-Stewart) external fixators.

Lengths are millimetres and angles degrees, with the unit in every field name. Every error is
an RFC 9457 `application/problem+json` body whose `errors[].pointer` names the field.
"""

logger = logging.getLogger("service.app")


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application (settings from the environment unless given)."""
    settings = settings if settings is not None else Settings()
    check_production_catalogue(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        configure_once(settings)
        # The core's compiled kernels, loaded (or compiled) now rather than on a patient's
        # first request.
        kernels.warm_up()
        database = Database.connect(settings.database_url, pool_size=settings.db_pool_size)
        app.state.database = database
        app.state.schema_head = script_head()
        # Sync routes and dependencies run on anyio's default thread limiter (40 by default);
        # it belongs to this event loop, so it is set here, not at import.
        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.threads
        app.state.side_limiter = anyio.CapacityLimiter(SIDE_THREADS)
        quiet_uvicorn_access()
        logger.info(
            "gsfixator %s serving: env=%s, database=%s, auth=%s, threads=%d",
            __version__,
            settings.env,
            database.engine.dialect.name,
            settings.auth,
            settings.threads,
        )
        if settings.auth == "off":
            logger.warning(
                "GSFIXATOR_AUTH=off: the API answers anyone without a key (development only)"
            )
        if settings.audit_secret is None:
            logger.warning(
                "GSFIXATOR_AUDIT_SECRET is not set: the audit log's request hashes use a random "
                "key of this process, which no one can check a request against later"
            )
        try:
            yield
        finally:
            app.state.refusals.flush(database)
            database.dispose()

    app = FastAPI(
        title="gsfixator",
        version=__version__,
        description=_DESCRIPTION,
        lifespan=lifespan,
        docs_url=None,  # served from the installed packages by service.docs_assets
        redoc_url=None,
        dependencies=[Depends(auth.deny_undeclared)],
    )
    app.state.settings = settings
    app.state.request_hash_key = auth.request_hash_key(settings)
    app.state.refusals = refusals.RefusalTally()
    # bad keys and failed sign-ins, per client address (the API's and the pages' together)
    app.state.auth_failures = WindowCounter(limit=settings.auth_failures_per_minute, window_s=60)
    app.state.plan_requests = WindowCounter(limit=settings.plans_per_minute, window_s=60)
    app.state.rendered = RenderedCache(settings.pdf_cache_size)
    app.state.planning_slots = PlanningSlots(settings.max_plans_in_flight)
    problems.install(app, observe=refusals.observe_problem)
    docs_assets.install(app)
    # The last added is the outermost: request ids wrap the access log, which wraps the body
    # limit and timeout, so a 413 or 408 carries a request id and is logged. A plan request
    # beyond the process's planning slots is refused next; then the API key is checked,
    # before anything reads the body; the JSON body checks read within that.
    app.add_middleware(FhirBodyMiddleware, patient_identifier_system=settings.fhir_patient_system)
    app.add_middleware(JsonBodyMiddleware)
    app.add_middleware(
        CredentialsMiddleware,
        settings=settings,
        failures=app.state.auth_failures,
        tally=app.state.refusals,
    )
    # A plan request beyond the process's slots is refused before its key is checked.
    app.add_middleware(PlanningSlotMiddleware, slots=app.state.planning_slots)
    app.add_middleware(BodyTimeoutMiddleware, timeout_s=settings.body_read_timeout_s)
    app.add_middleware(
        BodyLimitMiddleware,
        max_body_bytes=settings.max_body_bytes,
        larger_bodies={
            "/v1/radiographs": settings.max_radiograph_bytes,
            # the page's upload carries the file as base64: a third more than the file
            radiograph_pages.UPLOAD_PATH: settings.max_radiograph_bytes * 4 // 3 + 4096,
        },
    )
    app.add_middleware(SecurityHeadersMiddleware)
    app.add_middleware(AccessLogMiddleware)
    app.add_middleware(RequestIdMiddleware)
    app.include_router(health.router)
    app.include_router(plan_routes.router)
    app.include_router(checkup_routes.router)
    app.include_router(kinematics_routes.router)
    app.include_router(audit_routes.router)
    app.include_router(key_routes.router)
    app.include_router(prescription_routes.router)
    app.include_router(radiograph_routes.router)
    install_pages(app)  # the clinician's pages, /app/ (not in the OpenAPI)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title,
                version=app.version,
                description=app.description,
                routes=app.routes,
            )
            schema = auth.document_roles(schema, app.routes)
            schema = problems.document_security_problems(schema)
            schema = problems.document_steps_limit(schema, settings.max_steps)
            schema = problems.document_media_type_problems(schema)
            app.openapi_schema = problems.document_problem_media_type(schema)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
