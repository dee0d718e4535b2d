# The pipeline as a service: `mcdp server` (Prefect's server with mcdp's check on new runs) on
# PostgreSQL, deployment registration, CPU workers for every pool, a report server and a Dask
# cluster for render/patch tasks; NVIDIA GPU workers with the `gpu` profile. Secrets come from
# files (docker/secrets/), every service has resource limits, third-party images are pinned by
# digest. See docs/deploy.md and docs/operations.md.
#   mkdir -p docker/secrets && (umask 077; openssl rand -hex 24 > docker/secrets/postgres_password;
#     echo "admin:$(openssl rand -hex 24)" > docker/secrets/prefect_auth)
#   docker compose -f docker/compose.yaml up -d --build
#   COMPOSE_PROFILES=gpu docker compose -f docker/compose.yaml up -d   # with NVIDIA GPUs
name: mcdp

x-cpu-image: &cpu-image
  image: ${MCDP_CPU_IMAGE:-mcdp-cpu:latest}  # a pushed image by digest: registry/mcdp-cpu@sha256:...
  build:
    context: ..
    dockerfile: docker/Dockerfile.cpu
    args:
      EXTRA_PACKAGES: ${MCDP_EXTRA_PACKAGES:-}

x-gpu-image: &gpu-image
  image: ${MCDP_GPU_IMAGE:-mcdp-gpu:latest}
  build:
    context: ..
    dockerfile: docker/Dockerfile.gpu
    args:
      EXTRA_PACKAGES: ${MCDP_EXTRA_PACKAGES:-}

# Everything that talks to the Prefect API (workers, their flow runs, Dask workers' task runs);
# the auth string is read from the secret file (`mcdp`, and Dask workers through the preload
# `services.env`).
x-client-env: &client-env
  PREFECT_API_URL: http://prefect-server:4200/api
  PREFECT_API_AUTH_STRING_FILE: /run/secrets/prefect_auth
  PREFECT_SERVER_ANALYTICS_ENABLED: "false"

# Prefect workers: their flow runs send tasks to the Dask cluster (empty value: run them in
# the flow-run process instead) and link reports to the `reports` service.
x-worker-env: &worker-env
  <<: *client-env
  MCDP_DASK_ADDRESS: ${MCDP_DASK_ADDRESS-tcp://dask-scheduler:8786}
  MCDP_REPORTS_URL: ${MCDP_REPORTS_URL:-http://localhost:8080}/files/
  MCDP_REPORTS_ROOT: /data

x-gpu-devices: &gpu-devices
  - driver: nvidia
    count: 1
    capabilities: [gpu, compute, utility, graphics]

x-after-registration: &after-registration
  registrar:
    condition: service_completed_successfully
  dask-scheduler:
    condition: service_healthy

# `mcdp serve --http-port 8080` answers /health 200 while every worker of the process has had a
# poll answered by the API within two polling intervals, 503 otherwise.
x-worker-health: &worker-health
  test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://localhost:8080/health', timeout=3)"]
  interval: 30s
  timeout: 5s
  retries: 3
  start_period: 60s

services:
  postgres:
    image: postgres:17.6-bookworm@sha256:f3bd19c606e442c3d7bdfa8002e03fe260a1023351e0ea4598032022b68dd6e3
    environment:
      POSTGRES_USER: prefect
      POSTGRES_DB: prefect
      POSTGRES_PASSWORD_FILE: /run/secrets/postgres_password
    secrets: [postgres_password]
    volumes:
      - pgdata:/var/lib/postgresql/data
    networks: [db]
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "prefect", "-d", "prefect"]
      interval: 5s
      timeout: 5s
      retries: 20
    deploy:
      resources:
        limits: {cpus: "${MCDP_POSTGRES_CPUS:-2}", memory: "${MCDP_POSTGRES_MEMORY:-2g}"}
    restart: unless-stopped

  # `mcdp server`: Prefect's server (API, UI, scheduler, retention) from the project's image, so
  # it runs the lock's Prefect, the clients' own, and refuses runs that break a model's rule.
  prefect-server:
    <<: *cpu-image
    command: ["server", "--host", "0.0.0.0", "--port", "4200"]
    environment:
      PREFECT_SERVER_DATABASE_DRIVER: postgresql+asyncpg
      PREFECT_SERVER_DATABASE_HOST: postgres
      PREFECT_SERVER_DATABASE_PORT: "5432"
      PREFECT_SERVER_DATABASE_USER: prefect
      PREFECT_SERVER_DATABASE_NAME: prefect
      PREFECT_SERVER_DATABASE_PASSWORD_FILE: /run/secrets/postgres_password
      PREFECT_SERVER_API_AUTH_STRING_FILE: /run/secrets/prefect_auth
      PREFECT_UI_API_URL: ${PREFECT_UI_API_URL:-http://localhost:4200/api}
      PREFECT_SERVER_ANALYTICS_ENABLED: "false"
      # retention: finished flow runs (their task runs, logs and artifacts) and events are deleted
      # after these many seconds (docs/operations.md)
      PREFECT_SERVER_SERVICES_DB_VACUUM_ENABLED: events,flow_runs
      PREFECT_SERVER_SERVICES_DB_VACUUM_RETENTION_PERIOD: ${MCDP_RUN_RETENTION_S:-2592000}
      PREFECT_SERVER_EVENTS_RETENTION_PERIOD: ${MCDP_EVENT_RETENTION_S:-604800}
    secrets: [postgres_password, prefect_auth]
    ports:
      - "${PREFECT_BIND:-127.0.0.1}:4200:4200"
    networks: [db, default]
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:  # /api/health answers without the auth string
      test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://localhost:4200/api/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 30
    deploy:
      resources:
        limits: {cpus: "${MCDP_SERVER_CPUS:-2}", memory: "${MCDP_SERVER_MEMORY:-2g}"}
    restart: unless-stopped

  # One-shot: work pools, the `gpu` limit, the automations and every deployment (idempotent),
  # with the shipped quickstart config as every form's default; the schedules stay paused
  # unless MCDP_SCHEDULES=on.
  registrar:
    <<: *cpu-image
    command: ["serve", "--no-work", "--config", "/app/configs/quickstart.yaml", "--runs-dir", "/data/runs",
              "--workdir", "/data", "--render-pool", "${MCDP_RENDER_POOL:-cpu}",
              "--gpu-slots", "${MCDP_GPU_SLOTS:-1}", "--schedules", "${MCDP_SCHEDULES:-off}"]
    environment:
      <<: *client-env
    secrets: [prefect_auth]
    depends_on:
      prefect-server:
        condition: service_healthy
    deploy:
      resources:
        limits: {cpus: "1", memory: 2g}
    restart: "no"

  # SIGTERM (docker compose stop, upgrades): no new runs, --grace-period for the running ones,
  # then they are stopped and marked Crashed; crashed dataset runs are resubmitted.
  cpu-worker:
    <<: *cpu-image
    command: ["serve", "--no-register", "--pool", "cpu", "--limit", "${MCDP_FLOW_RUNS_PER_WORKER:-2}",
              "--grace-period", "${MCDP_GRACE_PERIOD:-30}", "--http-port", "8080", "--scene-root", "/data/scenes"]
    environment:
      <<: *worker-env
    secrets: [prefect_auth]
    volumes:
      - work:/data
    networks: [default, dask]
    depends_on: *after-registration
    healthcheck: *worker-health
    init: true
    stop_grace_period: 75s
    deploy:
      replicas: ${MCDP_CPU_WORKERS:-1}
      resources:
        limits: {cpus: "${MCDP_WORKER_CPUS:-4}", memory: "${MCDP_WORKER_MEMORY:-16g}"}
    restart: unless-stopped

  # Works the gpu pool (training, denoise-store, full-pipeline) on the CPU, so the stack runs
  # every deployment without GPUs; set MCDP_CPU_TRAINERS=0 when gpu-worker takes that pool.
  cpu-trainer:
    <<: *cpu-image
    command: ["serve", "--no-register", "--pool", "gpu", "--limit", "1",
              "--grace-period", "${MCDP_GRACE_PERIOD:-30}", "--http-port", "8080", "--scene-root", "/data/scenes"]
    environment:
      <<: *worker-env
    secrets: [prefect_auth]
    volumes:
      - work:/data
    networks: [default, dask]
    depends_on: *after-registration
    healthcheck: *worker-health
    init: true
    stop_grace_period: 75s
    deploy:
      replicas: ${MCDP_CPU_TRAINERS:-1}
      resources:
        limits: {cpus: "${MCDP_WORKER_CPUS:-4}", memory: "${MCDP_WORKER_MEMORY:-16g}"}
    restart: unless-stopped

  gpu-worker:
    <<: *gpu-image
    profiles: [gpu]
    command: ["serve", "--no-register", "--pool", "gpu", "--limit", "1",
              "--grace-period", "${MCDP_GRACE_PERIOD:-30}", "--http-port", "8080", "--scene-root", "/data/scenes"]
    environment:
      <<: *worker-env
    secrets: [prefect_auth]
    volumes:
      - work:/data
    networks: [default, dask]
    depends_on: *after-registration
    healthcheck: *worker-health
    init: true
    stop_grace_period: 75s
    deploy:
      resources:
        limits: {cpus: "${MCDP_GPU_WORKER_CPUS:-8}", memory: "${MCDP_GPU_WORKER_MEMORY:-32g}"}
        reservations:
          devices: *gpu-devices
    restart: unless-stopped

  # The reports under the work volume (/files/...), which the runs' artifacts link to.
  reports:
    <<: *cpu-image
    command: ["serve", "--no-register", "--no-work", "--workdir", "/data", "--http-port", "8080"]
    environment:
      <<: *client-env
    secrets: [prefect_auth]
    volumes:
      - work:/data:ro
    ports:
      - "${PREFECT_BIND:-127.0.0.1}:${MCDP_REPORTS_PORT:-8080}:8080"
    depends_on:
      prefect-server:
        condition: service_healthy
    healthcheck: *worker-health
    init: true
    deploy:
      resources:
        limits: {cpus: "0.5", memory: 512m}
    restart: unless-stopped

  # Scheduler and workers run the project's image: Dask needs the same Python and
  # `distributed` everywhere, and workers import the pipeline to run its tasks. The cluster has
  # no auth of its own: it lives on the internal network `dask` only (no published port, no
  # route out); docs/operations.md for TLS when it must span machines.
  dask-scheduler:
    <<: *cpu-image
    entrypoint: ["dask"]
    command: ["scheduler", "--port", "8786", "--no-dashboard"]
    networks: [dask]
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('localhost', 8786), 3)"]
      interval: 5s
      timeout: 5s
      retries: 20
    deploy:
      resources:
        limits: {cpus: "1", memory: 2g}
    restart: unless-stopped

  dask-worker:
    <<: *cpu-image
    entrypoint: ["dask"]
    command: ["worker", "tcp://dask-scheduler:8786", "--nthreads", "1", "--no-dashboard",
              "--worker-port", "8788", "--preload", "services.env"]
    environment:
      <<: *client-env
    secrets: [prefect_auth]
    volumes:
      - work:/data
    networks: [default, dask]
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
      resources:
        limits: {cpus: "${MCDP_DASK_WORKER_CPUS:-4}", memory: "${MCDP_DASK_WORKER_MEMORY:-16g}"}
    restart: unless-stopped

  # Takes the render tasks of CUDA flow runs (Dask resource GPU=1).
  dask-gpu-worker:
    <<: *gpu-image
    profiles: [gpu]
    entrypoint: ["dask"]
    command: ["worker", "tcp://dask-scheduler:8786", "--nthreads", "1", "--no-dashboard",
              "--worker-port", "8788", "--resources", "GPU=1", "--preload", "services.env"]
    environment:
      <<: *client-env
    secrets: [prefect_auth]
    volumes:
      - work:/data
    networks: [default, dask]
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck: *dask-worker-health
    deploy:
      resources:
        limits: {cpus: "${MCDP_GPU_WORKER_CPUS:-8}", memory: "${MCDP_GPU_WORKER_MEMORY:-32g}"}
        reservations:
          devices: *gpu-devices
    restart: unless-stopped

# Files, never environment variables: `docker inspect` and /proc/PID/environ do not show them.
secrets:
  postgres_password:
    file: ./secrets/postgres_password
  prefect_auth:
    file: ./secrets/prefect_auth  # user:password

networks:
  default: {}
  db:  # PostgreSQL and the server only
    internal: true
  dask:  # the Dask cluster and the flow runs that use it; no auth, so no route in or out
    internal: true

volumes:
  pgdata:
  work:
