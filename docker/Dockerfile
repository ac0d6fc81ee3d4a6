# The recognition service: recognition-server and the recog CLI on Debian 12.
#
# Build from the repository root (the build context must be the root, not docker/):
#   docker build -f docker/Dockerfile -t recognition .
# Run with the catalogue in a named volume:
#   docker run -d --name recognition -p 50051:50051 -v recognition-db:/var/lib/recognition recognition
#   docker exec recognition recog list
# Flags after the image name replace the defaults below, e.g. `... recognition --max-concurrent=2`
# (ENTRYPOINT holds the binary and the paths; CMD holds the tunables).
#
# The store is one SQLite file in WAL mode: keep the volume on a local disk (never NFS/SMB), and let
# every server sharing it run on the same host.

# --- build: toolchain and -dev packages, exactly what scripts/install-deps.sh installs -------------
FROM debian:bookworm AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
# Only what CMake reads, so a developer's build/ trees and databases never enter the image (and a
# stale CMakeCache.txt cannot break the configure step).
COPY CMakeLists.txt CMakePresets.json ./
COPY proto proto
COPY vision vision
COPY store store
COPY server server
COPY client client
COPY bench bench
COPY tests tests
RUN cmake --preset release \
 && cmake --build --preset release --target recognition-server recog \
 && strip build/release/bin/recognition-server build/release/bin/recog

# --- runtime: shared libraries only, no compiler, no headers, no sample data ----------------------
FROM debian:bookworm-slim AS runtime
# The libraries the two binaries link (readelf -d), by Debian 12 package name; apt adds their
# dependencies. features2d is listed although --as-needed drops it today, since vision uses it.
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libsqlite3-0 \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
      libopencv-features2d406 libopencv-flann406 libopencv-calib3d406 libopencv-videoio406 \
      libopencv-contrib406 \
      libpcl-common1.13 libpcl-io1.13 libvtk9.1 \
 && rm -rf /var/lib/apt/lists/*
RUN groupadd --system recognition \
 && useradd --system --gid recognition --home-dir /var/lib/recognition --shell /usr/sbin/nologin \
      recognition \
 && install -d -o recognition -g recognition -m 0750 /var/lib/recognition
COPY --from=build /src/build/release/bin/recognition-server /src/build/release/bin/recog \
     /usr/local/bin/

USER recognition
WORKDIR /var/lib/recognition
# The catalogue (recognition.db plus its -wal and -shm files) lives here; declare it so it outlives
# the container. The directory is created above, owned by the non-root user, before the declaration.
VOLUME ["/var/lib/recognition"]
EXPOSE 50051
# `recog` inside the container talks to this server by default.
ENV RECOG_SERVER=127.0.0.1:50051

# Health: there is no grpc_health_probe in Debian and nothing may be downloaded at build time, so the
# image checks itself with `recog health`, which calls the standard grpc.health.v1 Check the server
# runs: SERVING once the store is open (exit 0), NOT_SERVING while it opens or drains, UNAVAILABLE
# when nothing listens (exit 1). Orchestrators with native gRPC probes (Kubernetes >= 1.24
# `grpc: {port: 50051}`) can probe the same service directly and ignore this HEALTHCHECK.
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
  CMD ["recog", "--deadline", "3", "health"]

# The server drains on SIGTERM: running calls get --shutdown-grace-seconds, then it exits 0. Keep
# `docker stop --time` above that grace.
STOPSIGNAL SIGTERM
ENTRYPOINT ["recognition-server", "--address=0.0.0.0:50051", "--store=/var/lib/recognition/recognition.db"]
CMD ["--shutdown-grace-seconds=8"]
