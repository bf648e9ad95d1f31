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
# Every package the set-up script installs comes from the same file.
grep -qF ".ci/packages.txt" "$root/.ci/setup.sh" || { echo "setup.sh: not reading .ci/packages.txt"; fail=1; }
[ "$fail" = 0 ] && echo "Dockerfile: ok"
exit "$fail"
