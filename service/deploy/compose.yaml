# Two bvhoptd sharing one PostgreSQL queue and one data volume: either daemon accepts
# submissions, claims jobs when a worker is free, and serves every job's report and
# artifacts. Put any HTTP load balancer in front of ports 8081 and 8082 (no session
# affinity is needed: a job's state is in the database, its files in the shared volume).
#
#   head -c 24 /dev/urandom | base64 > service/deploy/tokens   # bearer tokens, one a line
#   BVHOPT_PG_PASSWORD=$(head -c 18 /dev/urandom | base64) docker compose \
#       -f service/deploy/compose.yaml up --build
#
# On several machines: one PostgreSQL reachable from all, the data folder on a shared
# file system (NFS, CephFS, ...) mounted at the same path everywhere, and one bvhoptd per
# machine with its own --node name.
name: bvhopt

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_DB: bvhopt
      POSTGRES_USER: bvhopt
      POSTGRES_PASSWORD: ${BVHOPT_PG_PASSWORD:?set BVHOPT_PG_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "bvhopt", "-d", "bvhopt"]
      interval: 5s
      retries: 10

  bvhoptd-1: &bvhoptd
    build:
      context: ../..
      dockerfile: Dockerfile
    # libpq reads the password from PGPASSWORD, so it is not in the --store URI (which
    # the daemon may log without it, but need not hold it at all).
    environment:
      PGPASSWORD: ${BVHOPT_PG_PASSWORD:?set BVHOPT_PG_PASSWORD}
    command: ["--listen", "0.0.0.0:8080", "--data", "/var/lib/bvhopt/data",
              "--scenes", "/usr/local/share/bvhopt/scenes", "--tokens", "/etc/bvhopt/tokens",
              "--workers", "1", "--store", "postgresql://bvhopt@postgres:5432/bvhopt",
              "--node", "bvhoptd-1", "--lease-seconds", "30"]
    volumes:
      - bvhopt-data:/var/lib/bvhopt/data
      - ./tokens:/etc/bvhopt/tokens:ro
    ports:
      - "8081:8080"
    depends_on:
      postgres:
        condition: service_healthy
    stop_signal: SIGTERM
    stop_grace_period: 20s

  bvhoptd-2:
    <<: *bvhoptd
    command: ["--listen", "0.0.0.0:8080", "--data", "/var/lib/bvhopt/data",
              "--scenes", "/usr/local/share/bvhopt/scenes", "--tokens", "/etc/bvhopt/tokens",
              "--workers", "1", "--store", "postgresql://bvhopt@postgres:5432/bvhopt",
              "--node", "bvhoptd-2", "--lease-seconds", "30"]
    ports:
      - "8082:8080"

volumes:
  pgdata:
  bvhopt-data:
