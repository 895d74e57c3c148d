# Lantern server image: multi-stage (build with the Rust toolchain, run on a slim Debian).
# Build from the repository root:  docker build -f docker/Dockerfile -t lantern .
# (No docker engine runs on the development machines, so CI does not build this image.)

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
COPY web/dist /usr/share/lantern/web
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
