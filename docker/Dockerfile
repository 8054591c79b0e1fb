# syntax=docker/dockerfile:1
# mocap-refine image: mocap-refine-server (the entrypoint) and the mocap-refine CLI beside it.
#
#   docker build -f docker/Dockerfile -t mocap-refine:0.1.0 .          (from the repository root)
#   docker run --rm -p 50051:50051 -p 9464:9464 mocap-refine:0.1.0
#
# Without a Docker engine, docker/smoke-test builds it with buildah (docs/deploy.md).
# Build stage: the packages of scripts/debian-packages.txt, the one list (read here, not copied).
# Runtime stage: bookworm-slim with only the Debian packages owning the binaries' shared libraries.

ARG DEBIAN_RELEASE=bookworm

FROM debian:${DEBIAN_RELEASE} AS build
ARG DEBIAN_FRONTEND=noninteractive
COPY scripts/debian-packages.txt /tmp/debian-packages.txt
RUN apt-get update \
 && sed -e 's/#.*//' -e 's/[[:space:]]//g' /tmp/debian-packages.txt | grep -v '^$' \
      | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*

# One layer with the sources: Dockerfile.dockerignore (BuildKit reads it beside the Dockerfile;
# buildah gets --ignorefile) keeps only CMakeLists.txt, cmake/, core/, proto/, server/, client/.
# Tests are not built in the image (MOCAP_BUILD_TESTS=OFF); the test suites run on the host.
COPY . /src
WORKDIR /src
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOCAP_BUILD_TESTS=OFF \
 && cmake --build /build --target mocap-refine-server mocap-refine \
 && mkdir -p /out/bin \
 && install -m 0755 -s /build/bin/mocap-refine-server /build/bin/mocap-refine /out/bin/ \
 && for lib in $(ldd /out/bin/* | awk '$3 ~ /^\// {print $3}' | sort -u); do \
      real="$(readlink -f "${lib}")"; \
      dpkg -S "${lib}" 2>/dev/null || dpkg -S "${real}" 2>/dev/null || dpkg -S "${real#/usr}"; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt

FROM debian:${DEBIAN_RELEASE}-slim AS runtime
ARG DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && xargs apt-get install -y --no-install-recommends ca-certificates < /tmp/runtime-packages.txt \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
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
