# The server with its health check, and a one-shot client that smooths the bundled trajectory
# against it:  docker compose -f docker/compose.yaml up --build --abort-on-container-exit
services:
  posefair:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: posefair:latest
    ports:
      - "50051:50051"
    stop_signal: SIGTERM
    stop_grace_period: 25s  # beyond the server's --grace_seconds=20
    read_only: true
    healthcheck:
      test: ["CMD", "posefair", "health", "--server", "127.0.0.1:50051"]
      interval: 5s
      timeout: 3s
      retries: 5
      start_period: 5s

  smooth-once:
    image: posefair:latest
    depends_on:
      posefair:
        condition: service_healthy
    entrypoint: ["posefair"]
    command: ["smooth", "/usr/share/posefair/freiburg1_xyz-groundtruth.txt",
              "--server", "posefair:50051", "-o", "/dev/null"]
    restart: "no"
