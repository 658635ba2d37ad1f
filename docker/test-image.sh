#!/usr/bin/env bash
# Builds the posefair image, starts it with a token file, waits for health SERVING from the
# host, checks a call without the token is refused, smooths the bundled real trajectory from
# the host through the published port and checks every frame came back, checks the image's own HEALTHCHECK, sends SIGTERM and checks a clean exit within the
# grace period, and reports the image size (target under 200 MB). Uses docker when a Docker
# engine answers, else ../shared/tools/container-build.sh (rootful podman, a local Debian base).
# Needs the host build of the CLI (scripts/setup.sh) for the host-side calls.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
CLI=${CLI:-$ROOT/${BUILD_DIR:-build}/client/posefair}
PORT=${PORT:-50051}  # the image's own port: its HEALTHCHECK probes 127.0.0.1:50051
GRACE=5
TAG=localhost/posefair:test
NAME=posefair-image-test
DATA=data/freiburg1_xyz-groundtruth.txt
OUT=$(mktemp -d)
log() { echo "test-image: $*" >&2; }
fail() { log "FAILED: $*"; exit 1; }
[ -x "$CLI" ] || { log "building the host CLI first"; scripts/setup.sh; }

# The build context: the sources the image needs, the Dockerfile at its root (container-build.sh
# builds DIR/Dockerfile with DIR as the context).
CTX=$OUT/context
mkdir -p "$CTX"
cp -r CMakeLists.txt cmake core proto server client data "$CTX"/
cp docker/Dockerfile "$CTX"/Dockerfile
cp .dockerignore "$CTX"/

if ! docker info >/dev/null 2>&1; then
  BUILDER=${CONTAINER_BUILD:-$ROOT/../shared/tools/container-build.sh}
  if [ ! -f "$BUILDER" ] || [ "$(id -u)" -ne 0 ]; then
    log "skipped: no Docker engine, and no root or no $BUILDER for podman"
    exit 77  # ctest's "skipped"
  fi
fi
if docker info >/dev/null 2>&1; then
  ENGINE=(docker)
  RUN_FLAGS=(-p "127.0.0.1:$PORT:50051")
  LISTEN=()
  log "docker build"
  docker build -t "$TAG" "$CTX"
else
  log "no Docker engine: podman via ../shared/tools/container-build.sh"
  # HEALTHCHECK is a Docker-format instruction; OCI images drop it.
  BUILDAH_FORMAT=docker SKIP_RUN=1 bash "$BUILDER" "$CTX" "$TAG"
  # The same storage, runtime and ulimits the builder found to work here.
  ENGINE=(podman)
  if ! podman info >/dev/null 2>&1; then
    ENGINE=(podman --storage-driver vfs --root /var/lib/containers/storage-vfs --runroot /run/containers/storage-vfs)
  fi
  hard() { local v; v=$(ulimit -H "$1"); [ "$v" = unlimited ] && v=1048576; echo "$v"; }
  NOFILE=$(hard -n); NPROC=$(hard -u); [ "$NPROC" -gt 32768 ] && NPROC=32768
  RUN_FLAGS=(--network=host --ulimit "nofile=$NOFILE:$NOFILE" --ulimit "nproc=$NPROC:$NPROC")
  for rt in crun runc; do
    if command -v "$rt" >/dev/null && "${ENGINE[@]}" run --rm "${RUN_FLAGS[@]}" --runtime "$rt" "$TAG" --version >/dev/null 2>&1; then
      RUN_FLAGS+=(--runtime "$rt"); break
    fi
  done
  # Host networking here (no port publishing without a network backend), so the container's
  # port is the host's: $PORT must be free (and 50051 for the HEALTHCHECK check below).
  # No systemd here to time the HEALTHCHECK: it is run once by hand below instead.
  RUN_FLAGS+=(--health-interval=disable)
  LISTEN=(--listen=0.0.0.0:$PORT)
fi

"${ENGINE[@]}" rm -f "$NAME" >/dev/null 2>&1 || true
if "$CLI" health --server "127.0.0.1:$PORT" >/dev/null 2>&1; then fail "port $PORT is taken (PORT=...)"; fi
trap '"${ENGINE[@]}" rm -f "$NAME" >/dev/null 2>&1 || true; rm -rf "$OUT"' EXIT
SIZE=$("${ENGINE[@]}" image inspect --format '{{.Size}}' "$TAG")
log "image $TAG: $((SIZE / 1000000)) MB"
[ "$SIZE" -lt 200000000 ] || fail "image is $((SIZE / 1000000)) MB, over 200 MB"

# Secured as in a cluster: a token file mounted read-only (beyond loopback the server wants
# TLS or a token); health checks stay open.
printf '# test token\n%s\n' "posefair-image-test-$RANDOM$RANDOM" > "$OUT/tokens"
chmod 644 "$OUT/tokens"
"${ENGINE[@]}" run -d --name "$NAME" --read-only -v "$OUT/tokens:/etc/posefair/tokens:ro" \
  "${RUN_FLAGS[@]}" "$TAG" "${LISTEN[@]}" --grace_seconds=$GRACE \
  --auth_token_file=/etc/posefair/tokens >/dev/null
for i in $(seq 1 100); do
  "$CLI" health --server "127.0.0.1:$PORT" 2>/dev/null && break
  sleep 0.2
done
[ "$i" -lt 100 ] || { "${ENGINE[@]}" logs "$NAME" >&2; fail "no SERVING within 20 s"; }
log "health SERVING from the host after $i tries"

"$CLI" smooth "$DATA" --server "127.0.0.1:$PORT" -o /dev/null 2>/dev/null \
  && fail "a call without the token was served"
"$CLI" smooth "$DATA" --server "127.0.0.1:$PORT" --auth-token-file "$OUT/tokens" \
  -o "$OUT/smoothed.txt" 2>"$OUT/smooth.log" \
  || { cat "$OUT/smooth.log" >&2; fail "smoothing through the container failed"; }
cmp <(awk '!/^#/ {print $1}' "$DATA") <(awk '!/^#/ {print $1}' "$OUT/smoothed.txt") \
  || fail "frames or timestamps differ"
[ "$(grep -vc '^#' "$OUT/smoothed.txt")" -eq 3000 ] || fail "not 3000 frames back"
cmp -s "$DATA" "$OUT/smoothed.txt" && fail "the output equals the input (nothing smoothed)"
log "smoothed $DATA through the container: 3000 frames, timestamps as written"

if [ "${ENGINE[0]}" = podman ] && [ "$PORT" = 50051 ]; then
  "${ENGINE[@]}" healthcheck run "$NAME" || fail "the image's HEALTHCHECK failed"
  log "the image's HEALTHCHECK (posefair health inside) passes"
fi

START=$(date +%s.%N)
"${ENGINE[@]}" kill --signal TERM "$NAME" >/dev/null
CODE=$(timeout $((GRACE + 10)) "${ENGINE[@]}" wait "$NAME" | tail -1) || fail "no exit within the grace period"
ELAPSED=$(awk -v a="$START" -v b="$(date +%s.%N)" 'BEGIN {printf "%.1f", b - a}')
"${ENGINE[@]}" logs "$NAME" 2>&1 | tail -3 >&2
[ "$CODE" = 0 ] || fail "exit code $CODE after SIGTERM"
log "SIGTERM: exit 0 after $ELAPSED s (grace $GRACE s)"
log "OK"
