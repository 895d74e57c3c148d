# Lantern server image: multi-stage (the viewer with Node, the server with the Rust toolchain,
# run on a slim Debian as a non-root user). Build from the repository root (the root
# .dockerignore keeps target/ and node_modules out of the context):
#   docker build -f docker/Dockerfile -t lantern .

FROM node:22-bookworm-slim AS web
WORKDIR /web
COPY web/package.json web/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY web/ ./
RUN npm run build

FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release -p lantern --bin lantern

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home /var/lib/lantern lantern && mkdir -p /var/lib/lantern && chown lantern /var/lib/lantern
COPY --from=build /src/target/release/lantern /usr/local/bin/lantern
# No token and no key in the image: its config configures none (the first start prints an admin
# token once); mount a config with your tokens (as sha256) and a [tls] section with its files.
COPY config/server.toml /etc/lantern/server.toml
COPY --from=web /web/dist /usr/share/lantern/web
USER lantern
WORKDIR /var/lib/lantern
ENV LANTERN_LISTEN=0.0.0.0:8080 \
    LANTERN_DATABASE=/var/lib/lantern/lantern.db \
    LANTERN_DATA_DIR=/var/lib/lantern/assets \
    LANTERN_WEB_DIR=/usr/share/lantern/web \
    LANTERN_JSON_LOGS=true
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s CMD ["/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q ok <&3"]
ENTRYPOINT ["lantern", "serve", "--config", "/etc/lantern/server.toml"]
