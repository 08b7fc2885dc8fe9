# agv-planner: the planning service, one process with one uvicorn worker.
# The state (maps, routes, windows) is in memory: run one container, one worker.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /srv/agv-planner
COPY pyproject.toml README.md ./
COPY app ./app
RUN pip install . \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin agv

USER agv
ENV AGV_HOST=0.0.0.0 \
    AGV_PORT=8000
EXPOSE 8000

# The slim image has no curl: ask /healthz with Python.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:' + os.environ.get('AGV_PORT', '8000') + '/healthz', timeout=4)"]

CMD ["agv-planner", "serve"]
