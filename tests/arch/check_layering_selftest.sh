#!/bin/sh
# Plants violations in a scratch copy of the module folders and checks that
# check_layering.sh rejects each one.
set -u
checker=$1
src=$2
tmp=$(mktemp -d) || exit 2
trap 'rm -rf "$tmp"' EXIT
status=0
for case in upward print cxx loose store_up backend_out cli_out; do
    rm -rf "$tmp/tree"
    mkdir -p "$tmp/tree"
    cp -R "$src/core" "$src/scenes" "$src/jobs" "$tmp/tree/"
    mkdir -p "$tmp/tree/service"
    case $case in
        upward) printf '#include "jobs/report.h"\n' >> "$tmp/tree/core/src/aabb.c" ;;
        print) printf 'void f(void) { printf("x"); }\n' >> "$tmp/tree/scenes/src/planted.c" ;;
        cxx) : > "$tmp/tree/core/src/planted.cpp" ;;
        loose) : > "$tmp/tree/jobs/planted.c" ;;
        store_up) printf '#include "ray_judge.h"\n' >> "$tmp/tree/jobs/store/job_store.c" ;;
        backend_out) printf '#include "store_backend.h"\n' >> "$tmp/tree/jobs/pipeline/job_spec.c" ;;
        cli_out) printf '#include "cli_internal.h"\n' >> "$tmp/tree/jobs/pipeline/job_spec.c" ;;
    esac
    if sh "$checker" "$tmp/tree" > "$tmp/out" 2>&1; then
        echo "check_layering.sh accepted a planted '$case' violation"
        status=1
    fi
done
# And the unmodified copy passes.
rm -rf "$tmp/tree"
mkdir -p "$tmp/tree"
cp -R "$src/core" "$src/scenes" "$src/jobs" "$tmp/tree/"
if ! sh "$checker" "$tmp/tree"; then
    echo "check_layering.sh rejected the clean tree"
    status=1
fi
exit $status
