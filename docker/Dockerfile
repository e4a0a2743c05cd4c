# Cumulus render service: multi-stage image on debian:bookworm-slim.
#   build stage:   compilers and -dev packages (docker/packages-build.txt) plus the runtime list
#                  (lavapipe is needed to precompute the tables), a Release build of cumulus and
#                  cumulus-server, then `cumulus precompute` fills the LUT cache (~45-85 s on 2
#                  cores) and a few renders fill Mesa's shader cache.
#   runtime stage: docker/packages-runtime.txt (plus the two packages named below), the two
#                  binaries, both caches; a non-root user, 0.0.0.0:8080, a health check, tini.
# Build from the repository root (see docker/README.md):
#   podman build --format docker -f docker/Dockerfile -t cumulus .
#   docker build -f docker/Dockerfile -t cumulus .
# Written for podman 4.3 / buildah 1.28 as well as Docker: no heredocs. HEALTHCHECK is kept by
# podman only with --format docker.

ARG DEBIAN_IMAGE=debian:bookworm-slim

# ---------------------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS build
ENV DEBIAN_FRONTEND=noninteractive
# The package lists are defined once, in docker/*.txt ('#' starts a comment), shared with .ci/setup.
COPY docker/packages-build.txt docker/packages-runtime.txt /tmp/packages/
RUN sed -e 's/#.*//' /tmp/packages/packages-build.txt /tmp/packages/packages-runtime.txt > /tmp/packages/all \
 && apt-get update \
 && xargs -a /tmp/packages/all apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/packages

WORKDIR /src
COPY CMakeLists.txt ./
COPY shaders shaders
COPY renderer renderer
COPY service service
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCUMULUS_BUILD_TESTS=OFF \
 && cmake --build build --parallel "$(nproc)" --target cumulus cumulus-server \
 && strip build/service/cli/cumulus build/service/server/cumulus-server

# The LUT cache, computed once here so that a container is ready within a second or two of its
# start instead of after ~40 s. The cache key hashes every table parameter and the shaders'
# SPIR-V, never the device, so tables computed here are the ones the runtime stage would compute.
RUN build/service/cli/cumulus precompute --quiet --cache-dir /opt/cumulus/lut-cache \
 && ls -l /opt/cumulus/lut-cache

# Mesa's shader cache, filled by renders through the pipeline variants (the clear sky; clouds at
# every quality, hence every particle resolution; both blendings) at the default output size
# (some of lavapipe's compiled shaders depend on it): the first 1280x720 request then loads them
# instead of compiling them (measured in the container: ~2.3 s -> ~0.7 s; other sizes gain less).
# The key includes lavapipe's build and the CPU's features, so on another CPU it merely misses.
RUN export MESA_SHADER_CACHE_DIR=/opt/cumulus/mesa-shader-cache \
 && for set in clouds.quality=draft clouds.quality=normal clouds.quality=high clouds.blending=alpha; do \
      build/service/cli/cumulus bench sky clouds --repeat 2 --size 1280x720 --set "$set" \
        --cache-dir /opt/cumulus/lut-cache >/dev/null || exit 1; \
    done \
 && du -sh /opt/cumulus/mesa-shader-cache

# ---------------------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY docker/packages-runtime.txt /tmp/packages/
# Besides the shared runtime list, named here:
#   tini                PID 1 that forwards SIGTERM to the server and reaps zombies (container-only)
#   python3-minimal     satisfies mesa-vulkan-drivers' "python3 | python3-minimal" (a helper script
#                       nothing here runs) without python3's standard library
RUN sed -e 's/#.*//' /tmp/packages/packages-runtime.txt > /tmp/packages/all \
 && apt-get update \
 && xargs -a /tmp/packages/all apt-get install -y --no-install-recommends \
      tini python3-minimal \
 && rm -rf /var/lib/apt/lists/* /tmp/packages

# A fixed uid/gid so that Kubernetes' runAsNonRoot can verify it without a user name lookup.
RUN groupadd --gid 10001 cumulus \
 && useradd --uid 10001 --gid cumulus --home-dir /var/lib/cumulus --create-home --shell /usr/sbin/nologin cumulus

COPY --from=build /src/build/service/server/cumulus-server /src/build/service/cli/cumulus /usr/local/bin/
# Owned by the service user: a request with another atmosphere than Earth's computes its tables
# (~150 ms) and caches them here, in the container's writable layer (or a mounted volume).
COPY --from=build --chown=10001:10001 /opt/cumulus /opt/cumulus

ENV CUMULUS_ADDRESS=0.0.0.0 \
    CUMULUS_PORT=8080 \
    CUMULUS_CACHE_DIR=/opt/cumulus/lut-cache \
    MESA_SHADER_CACHE_DIR=/opt/cumulus/mesa-shader-cache \
    HOME=/var/lib/cumulus
USER 10001:10001
WORKDIR /var/lib/cumulus
EXPOSE 8080

# Readiness, not mere liveness: "healthy" once the device is up and the tables are loaded.
# The probe is bash's /dev/tcp (bash, grep and timeout are in every Debian image), so the image
# needs no HTTP client such as curl and its dependencies. It reads the port from CUMULUS_PORT:
# change the port with that variable rather than --port.
HEALTHCHECK --interval=10s --timeout=5s --start-period=60s --retries=3 \
  CMD ["/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/${CUMULUS_PORT:-8080} && printf 'GET /readyz HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && timeout 4 head -n 1 <&3 | grep -q ' 200 '"]

# tini as PID 1 forwards SIGTERM/SIGINT to cumulus-server, which finishes the requests in flight
# and exits 0. Arguments after the image name are cumulus-server flags (e.g. --queue-depth 16).
ENTRYPOINT ["/usr/bin/tini", "--", "/usr/local/bin/cumulus-server"]
CMD []
