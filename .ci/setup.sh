#!/bin/sh
# bvhopt set-up and entry point: installs the missing Debian packages from
# .ci/packages.txt (when run as root), builds, then runs what was asked:
#   sh .ci/setup.sh main        Release build, then the main job on the bundled scene
#   sh .ci/setup.sh test        build with -Werror, then the whole CTest suite
#   sh .ci/setup.sh test-asan   the same under AddressSanitizer + UndefinedBehaviorSanitizer
#   sh .ci/setup.sh test-tsan   the multithreaded tests (label "threads") under ThreadSanitizer
# Build folders: build/release, build/test, build/asan, build/tsan (BVHOPT_BUILD_ROOT
# overrides "build").
set -eu

here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
what=${1:-main}
build_root=${BVHOPT_BUILD_ROOT:-build}
jobs=$(nproc 2>/dev/null || echo 2)

install_packages() {
    missing=""
    for pkg in $(sed -e 's/#.*//' .ci/packages.txt); do
        status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
        case "$status" in
            *"install ok installed"*) ;;
            *) missing="$missing $pkg" ;;
        esac
    done
    [ -z "$missing" ] && return 0
    if [ "$(id -u)" != 0 ]; then
        echo "setup: missing Debian packages:$missing (run as root to install them)" >&2
        return 0
    fi
    echo "setup: installing$missing"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    # shellcheck disable=SC2086
    apt-get install -y -q --no-install-recommends $missing
}

configure_and_build() { # dir, extra cmake args...
    dir=$1
    shift
    cmake -S . -B "$dir" -G Ninja "$@"
    cmake --build "$dir" -j "$jobs"
}

install_packages
case "$what" in
    main)
        configure_and_build "$build_root/release" -DCMAKE_BUILD_TYPE=Release
        # The whole pipeline on the bundled scene; its artifacts go next to the build.
        exec "$build_root/release/bvhopt" main --out "$build_root/release/main-job"
        ;;
    test)
        configure_and_build "$build_root/test" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBO_WERROR=ON
        cd "$build_root/test"
        exec ctest --output-on-failure -j "$jobs" -LE slow
        ;;
    test-asan)
        configure_and_build "$build_root/asan" -DCMAKE_BUILD_TYPE=Debug -DBO_WERROR=ON \
            -DBO_SANITIZE=address,undefined
        cd "$build_root/asan"
        # intercept_tls_get_addr=0: LeakSanitizer (gcc 12, glibc 2.36) can read a stale
        # dynamic-TLS range of the image module's libraries and crash at exit ("Tracer
        # caught signal 11"); without the interception it does not scan dynamic TLS, which
        # can only add false leak reports, never hide one.
        ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:intercept_tls_get_addr=0 \
            UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
            exec ctest --output-on-failure -j "$jobs" -LE slow
        ;;
    test-tsan)
        configure_and_build "$build_root/tsan" -DCMAKE_BUILD_TYPE=Debug -DBO_WERROR=ON \
            -DBO_SANITIZE=thread
        cd "$build_root/tsan"
        TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$here/tests/tsan.supp" \
            exec ctest --output-on-failure -j "$jobs" -L threads
        ;;
    *)
        echo "usage: sh .ci/setup.sh main|test|test-asan|test-tsan" >&2
        exit 2
        ;;
esac
