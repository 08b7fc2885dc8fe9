# agv-planner: the planning service, one process with one uvicorn worker.
# The state (maps, routes, windows) is in memory and in /var/lib/agv-planner/state.sqlite
# (a volume: mount it to keep the state across containers); run one container, one worker.

# Builder: a compiler builds the wheel, the C++ planning engine (native/) compiled inside
# it by scikit-build-core (CMake and Ninja come from PyPI as build requirements).
FROM python:3.11-slim AS builder
RUN apt-get update \
    && apt-get install -y --no-install-recommends g++ \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY pyproject.toml README.md ./
COPY native ./native
COPY app ./app
RUN pip wheel --no-cache-dir --no-deps --wheel-dir /wheels .

# Runtime: the slim image with the wheel installed, no compiler.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /srv/agv-planner
COPY --from=builder /wheels ./wheels
RUN pip install ./wheels/*.whl \
    && rm -rf ./wheels \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin agv \
    && mkdir -p /var/lib/agv-planner \
    && chown agv /var/lib/agv-planner

USER agv
ENV AGV_HOST=0.0.0.0 \
    AGV_PORT=8000 \
    AGV_STATE_PATH=/var/lib/agv-planner/state.sqlite
VOLUME /var/lib/agv-planner
EXPOSE 8000

# The slim image has no curl: ask /healthz with Python.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:' + os.environ.get('AGV_PORT', '8000') + '/healthz', timeout=4)"]

CMD ["agv-planner", "serve"]
