# posefair-server and the posefair CLI in a Debian bookworm image. Build from the repository
# root:  docker build -f docker/Dockerfile -t posefair .   (docker/test-image.sh builds and tests it)

# ---- build: the -dev packages and the project's own CMake, Release, the two binaries only
FROM debian:bookworm-slim AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential cmake libeigen3-dev libabsl-dev \
      libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc grpc-proto \
      prometheus-cpp-dev libtinygltf-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY cmake cmake
COPY core core
COPY proto proto
COPY server server
COPY client client
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DPOSEFAIR_BUILD_TESTS=OFF \
      -DPOSEFAIR_BUILD_BENCH=OFF \
 && cmake --build /build -j"$(nproc)" --target posefair-server posefair \
 && strip /build/server/posefair-server /build/client/posefair

# ---- runtime: the shared libraries the binaries link (libgrpc++1.51 pulls gRPC, protobuf,
# Abseil, re2, c-ares and OpenSSL; libprometheus-cpp-pull1.0 the metrics and civetweb;
# libtinygltf2d the CLI's glTF files), a non-root user, nothing else
FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libgrpc++1.51 \
      libprometheus-cpp-pull1.0 libtinygltf2d \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin posefair
COPY --from=build /build/server/posefair-server /build/client/posefair /usr/local/bin/
COPY data/freiburg1_xyz-groundtruth.txt data/cmu_131_01_walk_2s.bvh /usr/share/posefair/
USER 10001
EXPOSE 50051
# Metrics when --metrics_listen=0.0.0.0:9090 is passed (with --metrics_allow_remote or
# --insecure); off by default.
# SIGTERM: NOT_SERVING, new calls refused with UNAVAILABLE, in-flight calls finish within
# --grace_seconds, live streams flushed, exit 0 (the service issue's drain).
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD ["posefair", "health", "--server", "127.0.0.1:50051"]
# Beyond loopback the server wants TLS (--tls_cert, --tls_key) or tokens (--auth_token_file);
# the default command runs it open for local use and says so in its log. Pass arguments (they
# replace this CMD) to secure it, as docker/k8s/posefair.yaml does.
ENTRYPOINT ["posefair-server", "--listen=0.0.0.0:50051"]
CMD ["--grace_seconds=20", "--insecure"]
