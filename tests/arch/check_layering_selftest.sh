#!/bin/sh
# Plants violations in a scratch copy of the module folders and checks that
# check_layering.sh rejects each one.
set -u
checker=$1
src=$2
tmp=$(mktemp -d) || exit 2
trap 'rm -rf "$tmp"' EXIT
status=0
for case in upward print cxx; do
    rm -rf "$tmp/tree"
    mkdir -p "$tmp/tree"
    cp -R "$src/core" "$src/scenes" "$tmp/tree/"
    mkdir -p "$tmp/tree/jobs" "$tmp/tree/service"
    case $case in
        upward) printf '#include "jobs/report.h"\n' >> "$tmp/tree/core/src/aabb.c" ;;
        print) printf 'void f(void) { printf("x"); }\n' >> "$tmp/tree/scenes/src/planted.c" ;;
        cxx) : > "$tmp/tree/core/src/planted.cpp" ;;
    esac
    if sh "$checker" "$tmp/tree" > "$tmp/out" 2>&1; then
        echo "check_layering.sh accepted a planted '$case' violation"
        status=1
    fi
done
# And the unmodified copy passes.
rm -rf "$tmp/tree"
mkdir -p "$tmp/tree"
cp -R "$src/core" "$src/scenes" "$tmp/tree/"
if ! sh "$checker" "$tmp/tree"; then
    echo "check_layering.sh rejected the clean tree"
    status=1
fi
exit $status
