# bvhoptd, the bvhopt job service, on Debian 12. Installs the same package list as the
# README's set-up command (.ci/packages.txt), builds in Release, and runs the daemon as an
# unprivileged user. The daemon refuses to listen beyond loopback without bearer tokens:
# mount a token file (one token per line) at /etc/bvhopt/tokens, e.g.
#   docker run -p 8080:8080 -v $PWD/tokens:/etc/bvhopt/tokens:ro -v bvhopt-data:/var/lib/bvhopt IMAGE
FROM debian:12-slim

COPY .ci/packages.txt /tmp/bvhopt-packages.txt
RUN apt-get update \
    && sed -e '/# *test-only/d' -e 's/#.*//' /tmp/bvhopt-packages.txt | xargs apt-get install -y --no-install-recommends \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/bvhopt
COPY . .
RUN cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release \
    && cmake --build build/release \
    && install -m 0755 build/release/bvhopt /usr/local/bin/bvhopt \
    && install -m 0755 build/release/bvhoptd /usr/local/bin/bvhoptd \
    && install -D -m 0644 build/release/libbvhopt_imageio.so \
        /usr/local/lib/bvhopt/libbvhopt_imageio.so \
    && install -d /usr/local/share/bvhopt/scenes \
    && install -m 0644 scenes/files/*.pov /usr/local/share/bvhopt/scenes/

RUN useradd --system --create-home --home-dir /var/lib/bvhopt bvhopt \
    && install -d -o bvhopt -g bvhopt /var/lib/bvhopt/data
USER bvhopt
WORKDIR /var/lib/bvhopt
VOLUME ["/var/lib/bvhopt"]

EXPOSE 8080
# /healthz answers without a token; a daemon that stopped answering is restarted.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1

# SIGTERM drains: running jobs are requeued and finish after the next start.
STOPSIGNAL SIGTERM
ENTRYPOINT ["bvhoptd"]
CMD ["--listen", "0.0.0.0:8080", "--data", "/var/lib/bvhopt/data", \
     "--scenes", "/usr/local/share/bvhopt/scenes", "--tokens", "/etc/bvhopt/tokens", \
     "--workers", "1"]
