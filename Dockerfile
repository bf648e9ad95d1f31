# bvhopt on Debian 12. Installs the same package list as the README's set-up command
# (.ci/packages.txt), builds in Release and runs as an unprivileged user.
FROM debian:12-slim

COPY .ci/packages.txt /tmp/bvhopt-packages.txt
RUN apt-get update \
    && sed -e 's/#.*//' /tmp/bvhopt-packages.txt | xargs apt-get install -y --no-install-recommends \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/bvhopt
COPY . .
RUN cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release \
    && cmake --build build/release \
    && install -m 0755 build/release/bvhopt /usr/local/bin/bvhopt \
    && install -D -m 0644 build/release/libbvhopt_imageio.so \
        /usr/local/lib/bvhopt/libbvhopt_imageio.so

RUN useradd --system --create-home --home-dir /var/lib/bvhopt bvhopt
USER bvhopt
WORKDIR /var/lib/bvhopt

# The main job on the bundled scene; pass other arguments to run another command,
# e.g. `docker run IMAGE optimize /data/scene.obj --collapse`.
ENTRYPOINT ["bvhopt"]
CMD ["main", "--scene", "/opt/bvhopt/scenes/files/bunny_npm.obj.gz"]
