# phui with Docker Compose (docs/ci.md). From the repo root:
#   PHUI_TOKEN=secret docker compose -f docker/compose.yaml up -d server   # the server
#   docker compose -f docker/compose.yaml run --rm test                    # scripts/test
#   docker compose -f docker/compose.yaml --profile stress run --rm stress # phui stress
# Checked by scripts/check-docker (services, ports, volumes, token, profiles).
name: phui

x-image: &image
  image: phui:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile

services:
  server:
    <<: *image
    # `phui serve --bind 0.0.0.0 ...` is the image's default command
    ports:
      - "${PHUI_PORT:-8765}:8765"
    environment:
      # the control token; clients without it may only observe
      PHUI_TOKEN: ${PHUI_TOKEN:?set PHUI_TOKEN to the control token}
    volumes:
      - runs:/var/lib/phui/runs
    restart: unless-stopped

  # The README's test command inside the build stage (the whole toolchain is there).
  test:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: build
    image: phui-build:latest
    command: ["scripts/test"]
    profiles: ["test"]

  # Headless multi-UAV stress run (issue 7's `phui stress`), summary into the runs volume.
  stress:
    <<: *image
    command: ["stress", "--vehicles", "100", "--duration", "30", "--out", "/var/lib/phui/runs/stress-summary.json"]
    volumes:
      - runs:/var/lib/phui/runs
    profiles: ["stress"]

volumes:
  runs:
