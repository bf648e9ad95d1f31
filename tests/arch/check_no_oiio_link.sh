#!/bin/sh
# bvhopt must not link OpenImageIO: it is loaded on the first image call (jobs/images/img.c),
# because its ~260 shared libraries cost 0.5 s of start-up for every run.
set -u
exe=${1:?usage: check_no_oiio_link.sh BVHOPT}
module=${2:?module path}
if ldd "$exe" | grep -q 'libOpenImageIO'; then
    echo "$exe links OpenImageIO directly:"
    ldd "$exe" | grep 'libOpenImageIO'
    exit 1
fi
if ! ldd "$module" | grep -q 'libOpenImageIO'; then
    echo "$module does not link OpenImageIO"
    exit 1
fi
echo "bvhopt loads OpenImageIO only through $module: ok"
