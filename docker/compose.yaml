# docker compose -f docker/compose.yaml up --build
# The database and uploaded assets live in the `lantern-data` volume. Tokens: mount your own
# server.toml over /etc/lantern/server.toml (see docs/operations.md), never ship the defaults.
services:
  lantern:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8080:8080"
    volumes:
      - lantern-data:/var/lib/lantern
      # - ./server.toml:/etc/lantern/server.toml:ro
    environment:
      LANTERN_FILTER__PARTICLES: "10000"
    stop_grace_period: 30s   # SIGTERM: the server drains its trackers before exiting
    restart: unless-stopped
volumes:
  lantern-data:
