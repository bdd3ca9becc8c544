# kcurve service image. Multi-stage; the base is an ARG so production can use a slim Python
# image and CI a locally made Debian base (scripts/container-check.sh).
ARG BASE=python:3.11-slim-bookworm

FROM ${BASE} AS build
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1 PYTHONDONTWRITEBYTECODE=1
RUN python3 -m venv /opt/venv
COPY requirements.lock /tmp/requirements.lock
RUN /opt/venv/bin/pip install --require-hashes -r /tmp/requirements.lock
WORKDIR /app
COPY solver/ solver/
COPY service/ service/
COPY api/ api/
# Compile the numba kernels once, into the image: what every worker's start-up warm-up runs
# (every family, its export, the vectorizer; ~75 s cold, ~2 s from this cache). The
# running container's root filesystem is read-only, so a kernel left out here would be
# compiled again by every worker of every pod.
ENV NUMBA_CACHE_DIR=/app/.numba-cache
RUN /opt/venv/bin/python -c "from service.runtime import warm; warm()"

FROM ${BASE}
RUN (getent passwd kcurve >/dev/null || useradd --system --uid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin kcurve)
COPY --from=build /opt/venv /opt/venv
COPY --from=build --chown=10001:10001 /app /app
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    KCURVE_HOST=0.0.0.0 \
    KCURVE_PORT=8080
WORKDIR /app
USER 10001:10001
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; urllib.request.urlopen('http://127.0.0.1:' + os.environ.get('KCURVE_PORT', '8080') + '/healthz', timeout=2); sys.exit(0)"]
CMD ["python", "-m", "service"]
