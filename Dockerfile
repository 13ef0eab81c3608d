# paperviz in a container: the web server on port 8000 (live demo, API), kernels compiled at build.
#   docker build -t paperviz . && docker run -p 8000:8000 paperviz      → http://localhost:8000/
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/var/cache/paperviz/numba \
    PAPERVIZ_DATA_DIR=/data

WORKDIR /app
COPY pyproject.toml README.md ./
COPY paperviz ./paperviz
COPY webapp ./webapp
# What serving needs and nothing more: no test or cluster extras (a Ray image: docs/cluster.md).
RUN pip install .

# Compile every numba kernel now, into NUMBA_CACHE_DIR, so the server is ready in seconds.
RUN python -c "from webapp.workers.worker import _warm_up; _warm_up()"

# Run as a user of its own; it owns the data folder (the sample sessions to start with).
COPY sessions/*.mcap sessions/README.md /data/
RUN useradd --create-home --uid 10001 paperviz \
    && chown -R paperviz /data /var/cache/paperviz
USER paperviz

EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=5s --start-period=90s --retries=3 \
    CMD ["python", "-c", "import json, sys, urllib.request; r = urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4); sys.exit(0 if json.load(r)['status'] == 'ok' else 1)"]
CMD ["paperviz", "serve", "--host", "0.0.0.0", "--port", "8000"]
