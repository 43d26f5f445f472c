# bearing-cm API image. Build from the repository root:
#   docker build -f docker/Dockerfile -t bearing-cm .
FROM python:3.11-slim AS build
WORKDIR /src
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH PIP_NO_CACHE_DIR=1
COPY pyproject.toml README.md ./
COPY model ./model
COPY service ./service
RUN pip install '.[service]'

FROM python:3.11-slim AS runtime
RUN useradd --create-home --uid 10001 bcm
COPY --from=build /opt/venv /opt/venv
WORKDIR /app
COPY migrations ./migrations
RUN mkdir -p /app/data && chown bcm:bcm /app/data
ENV PATH=/opt/venv/bin:$PATH \
    BCM_MIGRATIONS_DIR=/app/migrations \
    BCM_DATA_DIR=/app/data \
    NUMBA_CACHE_DIR=/app/data/numba-cache
USER bcm
EXPOSE 8000
# `serve` runs the migrations, then starts uvicorn
CMD ["bearing-cm", "serve", "--host", "0.0.0.0", "--port", "8000"]
