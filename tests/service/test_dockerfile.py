"""The container image, built and run for real: podman builds the Dockerfile, and the image's
file system is entered by ``chroot`` (from ``podman mount``), as the image's ``USER``, in its
``WORKDIR``, with its ``ENV`` and nothing else, where it migrates, makes a key, serves its own
``CMD`` in production with a hospital's strut catalogue, and plans.

podman runs no container here: the machines' runtime cannot set resource limits, so the test
does what an engine would do with the image's configuration itself. The base image
``python:3.11-slim`` is made on the machine by ``.ci/base-image`` (Debian bookworm by
debootstrap, bookworm's Python 3.11). The build mounts the host's CA certificates and pip
configuration, so that pip inside it reaches the package index this machine uses. Where podman,
root or the base image is missing the build test skips, and fails under ``CI=true``.

A few minutes the first time (pip installs the dependencies inside the build); podman's layer
cache makes the second pass of ``make test`` (PostgreSQL) build in seconds.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from service.examples import paper_example_request
from tests.service import procs

ROOT = Path(__file__).resolve().parents[2]
BASE_IMAGE = "python:3.11-slim"
#: The image the suite builds, kept (one tag, overwritten) so that podman's layer cache serves
#: the next build.
TAG = "localhost/gsfixator-test:suite"
BUILD_TIMEOUT_S = 1800
#: Host files the build mounts read-only, where they exist: CA certificates and pip's settings.
BUILD_MOUNTS = ("/etc/ssl/certs", "/etc/pip.conf", "/etc/xdg/pip")


def _podman(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["podman", *args], capture_output=True, text=True, timeout=timeout, check=False
    )


def _podman_unavailable() -> str | None:
    if shutil.which("podman") is None:
        return "no podman on this machine (.ci/run installs it)"
    if os.geteuid() != 0:
        return "entering the image by chroot (podman mount) needs root"
    if _podman("image", "exists", BASE_IMAGE).returncode != 0:
        return f"no {BASE_IMAGE} base image in podman's store (bash .ci/base-image makes it)"
    return None


def podman_or_skip() -> None:
    """Skip without podman, root or the base image; fail instead under ``CI=true``."""
    reason = _podman_unavailable()
    if reason is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(reason)
    pytest.skip(reason)


@dataclass(frozen=True)
class Image:
    """A built image's root file system (a container's, writable) and its configuration."""

    rootfs: Path
    uid: int
    gid: int
    workdir: str
    env: dict[str, str]
    cmd: list[str]

    def run(
        self, *args: str, env: dict[str, str] | None = None, **popen: Any
    ) -> subprocess.Popen[bytes]:
        """``ARGS`` inside the image: chroot to its file system, its working directory, its
        user and group, its environment (and ``env``) alone; ``PATH`` is the image's."""
        rootfs, workdir, uid, gid = self.rootfs, self.workdir, self.uid, self.gid

        def enter() -> None:  # in the child, before exec
            os.chroot(rootfs)
            os.chdir(workdir)
            os.setgroups([])
            os.setgid(gid)
            os.setuid(uid)

        # subprocess looks ARGS[0] up along the environment's PATH, exec'd after the chroot
        return subprocess.Popen(
            list(args), env={**self.env, **(env or {})}, preexec_fn=enter, **popen
        )

    def command(self, *args: str, env: dict[str, str] | None = None) -> str:
        """Run ``ARGS`` in the image to its end: its standard output, or fail with both."""
        process = self.run(*args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        out, err = process.communicate(timeout=procs.COMMAND_TIMEOUT_S)
        assert process.returncode == 0, f"{args} exited {process.returncode}:\n{out!r}\n{err!r}"
        return out.decode()


def _build() -> float:
    """Build the Dockerfile into ``TAG``; the seconds it took."""
    mounts = [f"--volume={m}:{m}:ro" for m in BUILD_MOUNTS if Path(m).exists()]
    started = time.monotonic()
    build = _podman(
        "build",
        "--isolation=chroot",
        "--network=host",
        "--pull=never",
        "--format=docker",  # keeps HEALTHCHECK, which the OCI format has no field for
        *mounts,
        f"--tag={TAG}",
        str(ROOT),
        timeout=BUILD_TIMEOUT_S,
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    return time.monotonic() - started


@pytest.fixture(scope="module")
def image() -> Iterator[Image]:
    podman_or_skip()
    seconds = _build()
    print(f"podman build of the Dockerfile: {seconds:.0f} s")  # shown with -s; bench/ has none
    config = json.loads(_podman("image", "inspect", TAG).stdout)[0]["Config"]
    container = _podman("create", TAG).stdout.strip()
    assert container, "podman create made no container"
    try:
        mounted = _podman("mount", container)
        assert mounted.returncode == 0, mounted.stderr
        rootfs = Path(mounted.stdout.strip())
        user, _, group = config["User"].partition(":")
        workdir = config.get("WorkingDir") or "/"
        (rootfs / workdir.lstrip("/")).mkdir(parents=True, exist_ok=True)  # as an engine does
        yield Image(
            rootfs=rootfs,
            uid=int(user),
            gid=int(group or user),
            workdir=workdir,
            env=dict(item.split("=", 1) for item in config["Env"]),
            cmd=list(config["Cmd"]),
        )
    finally:
        _podman("umount", container)
        _podman("rm", "--force", container)


def _served_on(cmd: list[str], port: int) -> list[str]:
    """The image's ``CMD`` on loopback and ``port`` (the host's network is shared here, where
    its own ``0.0.0.0:8000`` may be taken)."""
    served = list(cmd)
    served[served.index("--host") + 1] = procs.LOOPBACK
    served[served.index("--port") + 1] = str(port)
    return served


def test_the_image_migrates_serves_in_production_and_plans(
    image: Image, backend: str, empty_database_url: str
) -> None:
    assert image.uid != 0 and image.env["GSFIXATOR_ENV"] == "production"
    assert image.command("id", "-u").strip() == str(image.uid)
    # The hospital's catalogue, mounted read-only in production (here: the generic struts).
    config = image.rootfs / "config"
    config.mkdir(exist_ok=True)
    shutil.copy(ROOT / "gsfixator_core" / "data" / "generic_struts.json", config / "struts.json")
    env = {"GSFIXATOR_STRUT_CATALOGUE": "/config/struts.json", "GSFIXATOR_LOG_LEVEL": "warning"}
    if backend == "postgresql":
        env["DATABASE_URL"] = empty_database_url  # else the image's SQLite file in /data
    image.command("gsfixator", "migrate", env=env)
    key = image.command(
        "gsfixator", "keys", "create", "--role", "integration", "--name", "ci", env=env
    )
    key = key.strip().splitlines()[-1]

    port = procs.free_port()
    log = (image.rootfs / "data" / "serve.log").open("wb")
    server = image.run(
        *_served_on(image.cmd, port),
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + procs.START_TIMEOUT_S
        while True:
            assert server.poll() is None, (image.rootfs / "data" / "serve.log").read_text()
            try:
                if procs.request(port, "GET", "/readyz", timeout=5).status == 200:
                    break
            except OSError:
                pass
            assert time.monotonic() < deadline, "the image's service was not ready in time"
            time.sleep(0.1)
        body = paper_example_request(1, patient_ref="MRN-image-1")
        created = procs.request(
            port,
            "POST",
            "/v1/plans",
            json.dumps(body).encode(),
            procs.bearer(key, Content_Type="application/json"),
        )
        assert created.status == 201, created.body
        plan = created.json()
        assert plan["patient_ref"] == "MRN-image-1" and len(plan["steps"]) == 11
        unkeyed = procs.request(port, "GET", f"/v1/plans/{plan['id']}")
        assert unkeyed.status == 401  # production requires keys
    finally:
        os.killpg(server.pid, 15)
        server.wait(timeout=30)
        log.close()


def test_dockerfile_runs_the_service_unprivileged_with_migrations_apart() -> None:
    text = (ROOT / "Dockerfile").read_text()
    assert "FROM python:3.11-slim" in text
    assert "USER 10001" in text
    assert 'CMD ["gsfixator", "serve", "--host", "0.0.0.0"' in text
    assert "HEALTHCHECK" in text and "/livez" in text
    assert "gsfixator migrate" in text  # documented as its own command, not run by CMD


def test_the_migrations_come_inside_the_wheel_not_beside_the_app() -> None:
    build, final = (ROOT / "Dockerfile").read_text().split("\nFROM ", 2)[1:]
    assert "COPY migrations ./migrations" in build  # built into service.db.migrations
    assert "migrations" not in final and "alembic.ini" not in final
