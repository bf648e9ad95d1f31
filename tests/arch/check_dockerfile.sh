#!/bin/sh
# The Dockerfile cannot be built here (no Docker engine), so this keeps it in step
# with the set-up command that CI does run: same package list, same build.
set -u
root=${1:?usage: check_dockerfile.sh SOURCE_DIR}
f="$root/Dockerfile"
fail=0
need() {
    if ! grep -qF -- "$1" "$f"; then
        echo "Dockerfile: missing '$1' ($2)"
        fail=1
    fi
}
need "FROM debian:12" "Debian 12 base, as the set-up command assumes"
need ".ci/packages.txt" "the one package list"
need "/# *test-only/d" "the service image leaves the list's test-only packages out"
# What the image would install: the list without its test-only lines. The daemon's own
# run-time needs must not be marked test-only.
image_pkgs=$(sed -e '/# *test-only/d' -e 's/#.*//' "$root/.ci/packages.txt")
for pkg in libmicrohttpd-dev libpq-dev povray libjs-dygraphs libopenimageio-dev; do
    echo "$image_pkgs" | grep -qx "$pkg" ||
        { echo "packages.txt: $pkg is needed by the service image but marked test-only"; fail=1; }
done
need "CMAKE_BUILD_TYPE=Release" "the Release build of 'setup.sh main'"
need "USER " "runs unprivileged"
need "lib/bvhopt/libbvhopt_imageio.so" "the image module where bvhopt looks for it (../lib/bvhopt)"
need "bvhoptd" "the image runs the daemon"
need "HEALTHCHECK" "a health check"
need "EXPOSE 8080" "the daemon's port"
need "/healthz" "the health check asks the daemon's liveness route"
need "share/bvhopt/scenes" "the bundled scenes the daemon's --scenes points at"
# Every flag the image passes to bvhoptd is one the daemon knows.
if [ -f "$root/service/src/svc_config.c" ]; then
    for flag in $(grep -o '"--[a-z-]*"' "$f" | tr -d '"' | sort -u); do
        grep -qF -- "\"$flag" "$root/service/src/svc_config.c" ||
            { echo "Dockerfile: bvhoptd flag $flag is unknown to service/src/svc_config.c"; fail=1; }
    done
fi
# The compose example of several daemons on one PostgreSQL queue: flags the daemon knows,
# one queue, one shared data volume, a different --node for each daemon.
c="$root/service/deploy/compose.yaml"
if [ ! -f "$c" ]; then
    echo "service/deploy/compose.yaml: missing (the README's multi-daemon example)"
    fail=1
else
    for flag in $(grep -o '"--[a-z-]*"' "$c" | tr -d '"' | sort -u); do
        grep -qF -- "\"$flag" "$root/service/src/svc_config.c" ||
            { echo "compose.yaml: bvhoptd flag $flag is unknown to svc_config.c"; fail=1; }
    done
    nodes=$(grep -o '"--node", "[^"]*"' "$c" | sort)
    [ "$(echo "$nodes" | wc -l)" -ge 2 ] && [ -z "$(echo "$nodes" | uniq -d)" ] ||
        { echo "compose.yaml: expected two or more daemons with different --node names"; fail=1; }
    [ "$(grep -o '"--store", "postgresql://[^"]*"' "$c" | sort -u | wc -l)" = 1 ] ||
        { echo "compose.yaml: the daemons must share one postgresql:// --store"; fail=1; }
    [ "$(grep -c 'bvhopt-data:/var/lib/bvhopt/data' "$c")" -ge 1 ] &&
        grep -q '<<: \*bvhoptd' "$c" ||
        { echo "compose.yaml: the daemons must share the bvhopt-data volume"; fail=1; }
    grep -q 'image: postgres:15' "$c" || { echo "compose.yaml: PostgreSQL 15 expected"; fail=1; }
fi
# Every package the set-up script installs comes from the same file.
grep -qF ".ci/packages.txt" "$root/.ci/setup.sh" || { echo "setup.sh: not reading .ci/packages.txt"; fail=1; }
[ "$fail" = 0 ] && echo "Dockerfile: ok"
exit "$fail"
