#!/bin/sh
# Fails when a module includes a header of a module above it
# (core <- scenes <- jobs <- service), when core or scenes print or exit, or when
# anything outside the OpenImageIO shim includes OIIO or is C++.
set -u
root=${1:?usage: check_layering.sh SOURCE_DIR}
cd "$root" || exit 2
fail=0

upward() { # module, forbidden include prefixes...
    mod=$1
    shift
    for dep in "$@"; do
        hits=$(grep -rnE "#[[:space:]]*include[[:space:]]*[<\"]$dep/" "$mod" 2>/dev/null)
        if [ -n "$hits" ]; then
            echo "layering: $mod must not include $dep headers:"
            echo "$hits"
            fail=1
        fi
    done
}
upward core scenes jobs service
upward scenes jobs service
upward jobs service

# Library code in core/ and scenes/ neither prints nor exits (comments excepted).
hits=$(grep -rnE '\b(printf|fprintf|puts|putchar|perror|exit|abort)[[:space:]]*\(' core scenes \
    --include='*.c' --include='*.h' | grep -vE ':[0-9]+:[[:space:]]*(/\*|\*|//)')
if [ -n "$hits" ]; then
    echo "core/ and scenes/ must not print or exit:"
    echo "$hits"
    fail=1
fi

# Core depends on libc, libm and threads only (stdio.h for snprintf: the print check
# above keeps it from writing anything).
hits=$(grep -rnhE '#[[:space:]]*include[[:space:]]*<[^>]+>' core | sed -E 's/.*<([^>]+)>.*/\1/' |
    sort -u | grep -vxE '(assert|ctype|errno|float|inttypes|limits|math|stdalign|stdarg|stdatomic|stdbool|stddef|stdint|stdio|stdlib|string|threads|time|pthread|emmintrin|xmmintrin|immintrin)\.h')
if [ -n "$hits" ]; then
    echo "core/ includes headers beyond libc/libm/threads:"
    echo "$hits"
    fail=1
fi
# The only C++ file is the OpenImageIO shim.
hits=$(find core scenes jobs service -name '*.cpp' -o -name '*.cc' -o -name '*.cxx' 2>/dev/null |
    grep -v '^jobs/images/img_oiio.cpp$')
if [ -n "$hits" ]; then
    echo "C++ outside the OpenImageIO shim:"
    echo "$hits"
    fail=1
fi

# jobs/ is one folder per part. Its sources live in those folders, never loose in jobs/
# (or in a catch-all jobs/src/).
if [ -d jobs ]; then
    hits=$(find jobs -maxdepth 1 -type f \( -name '*.c' -o -name '*.h' -o -name '*.cpp' \); \
        find jobs/src -type f 2>/dev/null)
    if [ -n "$hits" ]; then
        echo "jobs/: sources outside the part folders (store/, pipeline/, cli/, ...):"
        echo "$hits"
        fail=1
    fi
fi
# The job store is reached through jobs/job_store*.h only: its back-end interface and each
# back end's internals stay inside jobs/store/.
hits=$(grep -rnE '#[[:space:]]*include[[:space:]]*"(store_backend|job_store_internal|job_store_pg_internal)\.h"' \
    core scenes jobs service 2>/dev/null | grep -v '^jobs/store/')
if [ -n "$hits" ]; then
    echo "the job store's internals are included outside jobs/store/:"
    echo "$hits"
    fail=1
fi
# The store is the bottom of jobs/: it includes no header of another part (pipeline,
# cli, images, ...), only the public job_store headers, core's status and its own.
if [ -d jobs/store ]; then
    hits=$(grep -rnE '#[[:space:]]*include[[:space:]]*"[^"]+"' jobs/store |
        grep -vE '"(jobs/job_store[a-z_]*|core/status|store_backend|job_store_internal|job_store_pg_internal)\.h"')
    if [ -n "$hits" ]; then
        echo "jobs/store/ includes headers of other parts:"
        echo "$hits"
        fail=1
    fi
fi
# The command line is the top of jobs/: nothing else includes its private header.
hits=$(grep -rnE '#[[:space:]]*include[[:space:]]*"cli_internal\.h"' core scenes jobs service \
    2>/dev/null | grep -v '^jobs/cli/')
if [ -n "$hits" ]; then
    echo "cli_internal.h is included outside jobs/cli/:"
    echo "$hits"
    fail=1
fi

[ "$fail" = 0 ] && echo "layering: ok"
exit "$fail"
