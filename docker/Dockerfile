# syntax=docker/dockerfile:1
# mocap-refine image: mocap-refine-server (the entrypoint) and the mocap-refine CLI beside it.
#
#   docker build -f docker/Dockerfile -t mocap-refine:0.1.0 .          (from the repository root)
#   docker run --rm -p 50051:50051 -p 9464:9464 mocap-refine:0.1.0
#
# Without a Docker engine, docker/smoke-test builds it with buildah (docs/deploy.md).
# Build stage: the first block of scripts/debian-packages.txt (toolchain and libraries; the later
# blocks are host tools), read here, not copied. Runtime stage: bookworm-slim with only the Debian
# packages owning the binaries' shared libraries.
#
# Two optional mounts make a rebuild on a machine that has just built the project cheap; without
# them (e.g. under Docker) the image builds the same, from the network:
#   /var/cache/apt/host-archives  a directory of .deb files (the host's /var/cache/apt/archives,
#                                 read-only): apt takes a package from there instead of downloading
#   /ccache                       a ccache directory (the host's): the compile reuses its objects
# (buildah bud --volume HOST:CTR for the build stage; docker/smoke-test passes both when they
# exist, then builds the runtime stage without them).

ARG DEBIAN_RELEASE=bookworm

FROM debian:${DEBIAN_RELEASE} AS build
ARG DEBIAN_FRONTEND=noninteractive
COPY docker/apt-install scripts/debian-packages.txt /tmp/
RUN awk '/^[[:space:]]*#/ { if (n) exit; next } NF { print $1; n++ }' /tmp/debian-packages.txt \
      | xargs sh /tmp/apt-install \
 && rm /tmp/apt-install /tmp/debian-packages.txt \
 && dpkg-query -W -f '${binary:Package}=${Version}\n' | sed 's/^/build-stage package: /'

# One layer with the sources: Dockerfile.dockerignore (BuildKit reads it beside the Dockerfile;
# buildah gets --ignorefile) keeps only CMakeLists.txt, cmake/, core/, proto/, server/, client/,
# bench/ (CMakeLists.txt adds it; not built here) and the two files above.
# Tests are not built in the image (MOCAP_BUILD_TESTS=OFF); the test suites run on the host.
# The flags are scripts/setup's (Release, MOCAP_WERROR) and the build tree is a child of the
# source tree as there, so with CCACHE_BASEDIR the host's ccache entries match these compiles.
# ccache hashes LANG and LC_ALL: the smoke test passes the host's (unset by default).
COPY . /src
WORKDIR /src
ARG LANG
ARG LC_ALL
RUN if [ -d /ccache ] && [ -w /ccache ]; then \
      export CCACHE_DIR=/ccache CCACHE_BASEDIR=/src CCACHE_STATSLOG=/tmp/ccache-stats.log; \
    else \
      export CCACHE_DISABLE=1; \
    fi \
 && cmake -S . -B /src/build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOCAP_WERROR=ON \
      -DMOCAP_BUILD_TESTS=OFF \
 && cmake --build /src/build --target mocap-refine-server mocap-refine \
 && if [ -z "${CCACHE_DISABLE:-}" ]; then \
      ccache --show-log-stats | grep -E '^ *(Hits|Misses):'; rm -f /tmp/ccache-stats.log; fi \
 && mkdir -p /out/bin \
 && install -m 0755 -s /src/build/bin/mocap-refine-server /src/build/bin/mocap-refine /out/bin/ \
 && for lib in $(ldd /out/bin/* | awk '$3 ~ /^\// {print $3}' | sort -u); do \
      real="$(readlink -f "${lib}")"; \
      dpkg -S "${lib}" 2>/dev/null || dpkg -S "${real}" 2>/dev/null || dpkg -S "${real#/usr}"; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt \
 && rm -rf /src/build

FROM debian:${DEBIAN_RELEASE}-slim AS runtime
ARG DEBIAN_FRONTEND=noninteractive
COPY docker/apt-install /tmp/
COPY --from=build /out/runtime-packages.txt /tmp/
RUN xargs sh /tmp/apt-install ca-certificates < /tmp/runtime-packages.txt \
 && rm /tmp/apt-install /tmp/runtime-packages.txt \
 && groupadd --system --gid 65532 mocap \
 && useradd --system --uid 65532 --gid 65532 --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin mocap
COPY --from=build /out/bin/mocap-refine-server /out/bin/mocap-refine /usr/local/bin/
# Fails the build if a shared library of the binaries is missing from the runtime stage.
RUN ! ldd /usr/local/bin/mocap-refine-server /usr/local/bin/mocap-refine | grep 'not found'
USER 65532:65532
# Labels last: a new revision rebuilds only this metadata, not the layers above.
ARG DEBIAN_RELEASE
ARG VERSION=0.1.0
ARG REVISION=unknown
ARG SOURCE=https://github.com/mocap-refine/mocap-refine
LABEL org.opencontainers.image.title="mocap-refine" \
      org.opencontainers.image.description="Refines depth-sensor motion capture streamed over gRPC" \
      org.opencontainers.image.source="${SOURCE}" \
      org.opencontainers.image.version="${VERSION}" \
      org.opencontainers.image.revision="${REVISION}" \
      org.opencontainers.image.base.name="debian:${DEBIAN_RELEASE}-slim"
# 50051 gRPC (Refiner, health, reflection), 50052 plaintext health for probes, 9464 /metrics.
EXPOSE 50051 50052 9464
STOPSIGNAL SIGTERM
# Arguments after the image name replace this CMD; by default it listens on every interface.
ENTRYPOINT ["/usr/local/bin/mocap-refine-server"]
CMD ["--listen=0.0.0.0:50051", "--health_listen=0.0.0.0:50052", "--metrics_address=0.0.0.0:9464"]
