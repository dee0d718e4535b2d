# The pipeline as a service: Prefect server on PostgreSQL, deployment registration (schedules on),
# CPU workers for every pool, a report server and a Dask cluster for render/patch tasks; NVIDIA
# GPU workers with the `gpu` profile. See docs/deploy.md.
#   cp docker/.env.example docker/.env   # then set real secrets
#   docker compose -f docker/compose.yaml up -d --build
#   COMPOSE_PROFILES=gpu docker compose -f docker/compose.yaml up -d   # with NVIDIA GPUs
name: mcdp

x-cpu-image: &cpu-image
  image: mcdp-cpu:${MCDP_TAG:-latest}
  build:
    context: ..
    dockerfile: docker/Dockerfile.cpu
    args:
      EXTRA_PACKAGES: ${MCDP_EXTRA_PACKAGES:-}

x-gpu-image: &gpu-image
  image: mcdp-gpu:${MCDP_TAG:-latest}
  build:
    context: ..
    dockerfile: docker/Dockerfile.gpu
    args:
      EXTRA_PACKAGES: ${MCDP_EXTRA_PACKAGES:-}

# Everything that talks to the Prefect API (workers, their flow runs, Dask workers' task runs).
x-client-env: &client-env
  PREFECT_API_URL: http://prefect-server:4200/api
  PREFECT_API_AUTH_STRING: ${PREFECT_AUTH:?set PREFECT_AUTH (user:password) in docker/.env}
  PREFECT_SERVER_ANALYTICS_ENABLED: "false"

# Prefect workers: their flow runs send tasks to the Dask cluster (empty value: run them in
# the flow-run process instead) and link reports to the `reports` service.
x-worker-env: &worker-env
  <<: *client-env
  MCDP_DASK_ADDRESS: ${MCDP_DASK_ADDRESS-tcp://dask-scheduler:8786}
  MCDP_REPORTS_URL: ${MCDP_REPORTS_URL:-http://localhost:8080}/files/
  MCDP_REPORTS_ROOT: /data

x-gpu-device: &gpu-device
  resources:
    reservations:
      devices:
        - driver: nvidia
          count: 1
          capabilities: [gpu, compute, utility, graphics]

x-after-registration: &after-registration
  registrar:
    condition: service_completed_successfully
  dask-scheduler:
    condition: service_healthy

# `mcdp serve --http-port 8080` answers /health while every worker of the process polls.
x-worker-health: &worker-health
  test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://localhost:8080/health', timeout=3)"]
  interval: 30s
  timeout: 5s
  retries: 3
  start_period: 60s

services:
  postgres:
    image: postgres:17.6-bookworm
    environment:
      POSTGRES_USER: prefect
      POSTGRES_DB: prefect
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in docker/.env}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "prefect", "-d", "prefect"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  prefect-server:
    image: prefecthq/prefect:3.9.8-python3.11  # the prefect of docker/requirements.lock
    command: ["prefect", "server", "start", "--host", "0.0.0.0"]
    environment:
      PREFECT_SERVER_DATABASE_CONNECTION_URL: postgresql+asyncpg://prefect:${POSTGRES_PASSWORD}@postgres:5432/prefect
      PREFECT_SERVER_API_AUTH_STRING: ${PREFECT_AUTH:?set PREFECT_AUTH (user:password) in docker/.env}
      PREFECT_UI_API_URL: ${PREFECT_UI_API_URL:-http://localhost:4200/api}
      PREFECT_SERVER_ANALYTICS_ENABLED: "false"
    ports:
      - "${PREFECT_BIND:-127.0.0.1}:4200:4200"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:  # /api/health answers without the auth string
      test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://localhost:4200/api/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 30
    restart: unless-stopped

  # One-shot: work pools, the `gpu` limit, the automations and every deployment (idempotent),
  # with the shipped quickstart config as every form's default and the schedules on.
  registrar:
    <<: *cpu-image
    command: ["serve", "--no-work", "--config", "/app/configs/quickstart.yaml", "--runs-dir", "/data/runs",
              "--workdir", "/data", "--render-pool", "${MCDP_RENDER_POOL:-cpu}",
              "--gpu-slots", "${MCDP_GPU_SLOTS:-1}"]
    environment:
      <<: *client-env
    depends_on:
      prefect-server:
        condition: service_healthy
    restart: "no"

  # SIGTERM (docker compose stop, upgrades): no new runs, --grace-period for the running ones,
  # then they are stopped and marked Crashed; crashed dataset runs are resubmitted.
  cpu-worker:
    <<: *cpu-image
    command: ["serve", "--no-register", "--pool", "cpu", "--limit", "${MCDP_FLOW_RUNS_PER_WORKER:-2}",
              "--grace-period", "${MCDP_GRACE_PERIOD:-30}", "--http-port", "8080", "--scene-root", "/data/scenes"]
    environment:
      <<: *worker-env
    volumes:
      - work:/data
    depends_on: *after-registration
    healthcheck: *worker-health
    init: true
    stop_grace_period: 75s
    deploy:
      replicas: ${MCDP_CPU_WORKERS:-1}
    restart: unless-stopped

  # Works the gpu pool (training, denoise-store, full-pipeline) on the CPU, so the stack runs
  # every deployment without GPUs; set MCDP_CPU_TRAINERS=0 when gpu-worker takes that pool.
  cpu-trainer:
    <<: *cpu-image
    command: ["serve", "--no-register", "--pool", "gpu", "--limit", "1",
              "--grace-period", "${MCDP_GRACE_PERIOD:-30}", "--http-port", "8080", "--scene-root", "/data/scenes"]
    environment:
      <<: *worker-env
    volumes:
      - work:/data
    depends_on: *after-registration
    healthcheck: *worker-health
    init: true
    stop_grace_period: 75s
    deploy:
      replicas: ${MCDP_CPU_TRAINERS:-1}
    restart: unless-stopped

  gpu-worker:
    <<: *gpu-image
    profiles: [gpu]
    command: ["serve", "--no-register", "--pool", "gpu", "--limit", "1",
              "--grace-period", "${MCDP_GRACE_PERIOD:-30}", "--http-port", "8080", "--scene-root", "/data/scenes"]
    environment:
      <<: *worker-env
    volumes:
      - work:/data
    depends_on: *after-registration
    healthcheck: *worker-health
    init: true
    stop_grace_period: 75s
    deploy: *gpu-device
    restart: unless-stopped

  # The reports under the work volume (/files/...), which the runs' artifacts link to.
  reports:
    <<: *cpu-image
    command: ["serve", "--no-register", "--no-work", "--workdir", "/data", "--http-port", "8080"]
    environment:
      <<: *client-env
    volumes:
      - work:/data:ro
    ports:
      - "${PREFECT_BIND:-127.0.0.1}:${MCDP_REPORTS_PORT:-8080}:8080"
    depends_on:
      prefect-server:
        condition: service_healthy
    healthcheck: *worker-health
    init: true
    restart: unless-stopped

  # Scheduler and workers run the project's image: Dask needs the same Python and
  # `distributed` everywhere, and workers import the pipeline to run its tasks.
  dask-scheduler:
    <<: *cpu-image
    entrypoint: ["dask"]
    command: ["scheduler", "--port", "8786", "--no-dashboard"]
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('localhost', 8786), 3)"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  dask-worker:
    <<: *cpu-image
    entrypoint: ["dask"]
    command: ["worker", "tcp://dask-scheduler:8786", "--nthreads", "1", "--no-dashboard",
              "--worker-port", "8788"]
    environment:
      <<: *client-env
    volumes:
      - work:/data
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck: &dask-worker-health
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('localhost', 8788), 3)"]
      interval: 30s
      timeout: 5s
      retries: 3
      start_period: 30s
    deploy:
      replicas: ${MCDP_DASK_WORKERS:-2}
    restart: unless-stopped

  # Takes the render tasks of CUDA flow runs (Dask resource GPU=1).
  dask-gpu-worker:
    <<: *gpu-image
    profiles: [gpu]
    entrypoint: ["dask"]
    command: ["worker", "tcp://dask-scheduler:8786", "--nthreads", "1", "--no-dashboard",
              "--worker-port", "8788", "--resources", "GPU=1"]
    environment:
      <<: *client-env
    volumes:
      - work:/data
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck: *dask-worker-health
    deploy: *gpu-device
    restart: unless-stopped

volumes:
  pgdata:
  work:
