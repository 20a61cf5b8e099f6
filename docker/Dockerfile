# syntax=docker/dockerfile:1
# phui server image. A thin wrapper over the project's own scripts, so that what CI tests
# (scripts/install-deps, scripts/build, scripts/test on a Debian bookworm machine) is what
# the image does. Checked by scripts/check-docker (run from scripts/test); see docs/ci.md.
#
#   docker build -f docker/Dockerfile -t phui .                       # from the repo root
#   docker build -f docker/Dockerfile --build-arg RUN_TESTS=1 -t phui .   # + the whole test suite
#   docker run --rm -p 8765:8765 -e PHUI_TOKEN=secret phui
#   docker compose -f docker/compose.yaml up

# Node.js for the web client's toolchain (vite needs Node >= 20.19; bookworm's nodejs is
# 18). Only its node + npm are copied into the build stage; install-deps then keeps them.
ARG NODE_IMAGE=node:20-bookworm-slim
FROM ${NODE_IMAGE} AS node

# ---- build: the project's scripts on Debian bookworm ---------------------------------------
FROM debian:bookworm AS build
# RUN_TESTS=1 runs scripts/test (the README's test command, what CI runs) in the image
ARG RUN_TESTS=0
ENV DEBIAN_FRONTEND=noninteractive
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
COPY --from=node /usr/local/bin/node /usr/local/bin/node
COPY --from=node /usr/local/lib/node_modules/npm /usr/local/lib/node_modules/npm
RUN ln -s ../lib/node_modules/npm/bin/npm-cli.js /usr/local/bin/npm \
 && ln -s ../lib/node_modules/npm/bin/npx-cli.js /usr/local/bin/npx
WORKDIR /src
# Debian packages first, in a layer of their own: it only changes with install-deps.
COPY scripts/install-deps scripts/install-deps
RUN scripts/install-deps
COPY . .
# npm packages (lock files are in the tree now), then the Release build. PHUI_ARCH: the
# instruction set of our code (CMakeLists.txt); "auto" is x86-64-v3 when the building
# machine runs it, and the image then needs such a CPU: --build-arg PHUI_ARCH=x86-64 builds
# one for every x86-64 CPU (slower; results differ in the last bits).
ARG PHUI_ARCH=auto
RUN scripts/install-deps \
 && PHUI_BUILD_DIR=build PHUI_BUILD_TYPE=Release scripts/build -DPHUI_ARCH=${PHUI_ARCH}
# the web client, when the tree has one (web/dist is served by `phui serve --web`)
RUN mkdir -p web/dist \
 && if [ -f web/package.json ]; then cd web && npm run build; fi
RUN if [ "$RUN_TESTS" = "1" ]; then scripts/test; fi

# ---- runtime: the binary, its shared libraries, configs and the web client ----------------
FROM debian:bookworm-slim AS runtime
# Exactly the shared libraries build/phui needs (ldd), by Debian package; libc6, libgcc-s1
# and libstdc++6 are part of bookworm-slim. scripts/check-docker fails when this list
# misses a library of the built binary.
RUN apt-get update \
 && apt-get install -y --no-install-recommends libbullet3.24 libgmp10 \
 && rm -rf /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/phui --create-home --shell /usr/sbin/nologin phui \
 && mkdir -p /var/lib/phui/runs \
 && chown phui:phui /var/lib/phui/runs
COPY --from=build /src/build/phui /usr/local/bin/phui
COPY --from=build /src/configs /usr/share/phui/configs
COPY --from=build /src/web/dist /usr/share/phui/web
USER phui
# run directories (`record`, --runs-dir below) live on a volume
WORKDIR /var/lib/phui
VOLUME ["/var/lib/phui/runs"]
EXPOSE 8765
# the server answers plain HTTP on its websocket port (static files): one GET, no curl
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD ["phui", "health", "--port", "8765", "--timeout", "3"]
# The control token comes from the environment (PHUI_TOKEN), never from the command line.
ENTRYPOINT ["phui"]
CMD ["serve", "--bind", "0.0.0.0", "--port", "8765", "--web", "/usr/share/phui/web", "--runs-dir", "/var/lib/phui/runs"]
