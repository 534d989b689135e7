# syntax=docker/dockerfile:1
# gsfixator service image.
#   docker build -t gsfixator .
#   docker run --rm -v gsfixator-data:/data gsfixator gsfixator migrate     # migrations: own step
#   docker run -p 8000:8000 -v gsfixator-data:/data gsfixator               # the service
# Production plans need the hospital's strut catalogue (the shipped one is illustrative):
#   -v /srv/gsfixator/struts.json:/config/struts.json:ro \
#   -e GSFIXATOR_STRUT_CATALOGUE=/config/struts.json
# PostgreSQL instead of the SQLite file in /data: -e DATABASE_URL=postgresql+psycopg://...
# One process per core: -e GSFIXATOR_WORKERS=2 (each serves one request at a time by default).

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY gsfixator_core ./gsfixator_core
COPY service ./service
# The Alembic scripts go into the wheel as the package service.db.migrations.
COPY migrations ./migrations
RUN python -m venv /opt/venv \
    && /opt/venv/bin/pip install --no-cache-dir .

FROM python:3.11-slim
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    GSFIXATOR_DATA_DIR=/data \
    GSFIXATOR_ENV=production \
    NUMBA_CACHE_DIR=/var/cache/gsfixator-numba
RUN groupadd --system --gid 10001 gsfixator \
    && useradd --system --uid 10001 --gid gsfixator --home-dir /app --shell /usr/sbin/nologin gsfixator \
    && mkdir -p /data /var/cache/gsfixator-numba \
    && chown gsfixator:gsfixator /data
COPY --from=build /opt/venv /opt/venv
# The core's numba kernels compiled into the image; the cache stays writable by the service's
# user, which recompiles (once, at start-up) on a CPU the image was not built on.
RUN python -c "from gsfixator_core.kernels import warm_up; warm_up()" \
    && chown -R gsfixator:gsfixator /var/cache/gsfixator-numba
WORKDIR /app
USER 10001:10001
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD ["python", "-c", "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/livez', timeout=4).status != 200)"]
CMD ["gsfixator", "serve", "--host", "0.0.0.0", "--port", "8000"]
