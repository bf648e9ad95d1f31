#!/usr/bin/env python3
"""Writes the seed corpus of the scene_tar fuzz target (tests/fuzz/corpus/scene_tar/).

Tars the store must accept (one .pov, a wrapping folder, scene.pov among several, pax
and GNU long names, gzip; contiguous and GNU sparse entries and a repeated name, which
libarchive writes as plain files) and tars it must refuse, each for one reason: '..'
entries, absolute names, symbolic and hard links (pax linkpath too), device and fifo
entries, control characters and overlong names, a file naming the top folder, a huge
declared size, too many entries or bytes for the target's limits (32 entries, 256 KiB),
no .pov or several, clashing names, truncation. The target fixes ustar checksums
itself, so the seeds are written as tarfile makes them (less its padding). Run once; the
files are committed."""
import gzip
import io
import os
import tarfile

out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "scene_tar")
os.makedirs(out, exist_ok=True)

POV = b"camera { location <0, 0, -3> look_at <0, 0, 0> }\n" \
      b"light_source { <2, 4, -3> color rgb 1 }\n" \
      b"#include \"part.inc\"\n"
INC = b"sphere { <0, 0, 0>, 1 pigment { color rgb 1 } }\n"


def member(name, data=b"", kind=tarfile.REGTYPE, **attrs):
    ti = tarfile.TarInfo(name)
    ti.type = kind
    ti.mtime = 1700000000  # fixed: the seeds are reproducible
    ti.mode = 0o755 if kind == tarfile.DIRTYPE else 0o644
    ti.size = len(data) if kind in (tarfile.REGTYPE, tarfile.CONTTYPE) else 0
    for k, v in attrs.items():
        setattr(ti, k, v)
    return ti, (data if ti.size else None)


def tar_bytes(members, fmt=tarfile.USTAR_FORMAT):
    """The tar without tarfile's padding to 10 KiB: the members, then the two zero
    blocks that end an archive (small seeds mutate faster)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=fmt) as t:
        for ti, data in members:
            t.addfile(ti, io.BytesIO(data) if data is not None else None)
        end = t.offset
    return buf.getvalue()[:end + 1024]


def write(name, data):
    with open(os.path.join(out, name), "wb") as f:
        f.write(data)


def tar(name, members, fmt=tarfile.USTAR_FORMAT):
    write(name, tar_bytes(members, fmt))


# Accepted.
tar("ok_single", [member("scene.pov", POV)])
tar("ok_other_name", [member("room.pov", POV), member("part.inc", INC)])
tar("ok_dot_slash", [member("./", kind=tarfile.DIRTYPE), member("./a.POV", POV),
                     member(".//inc//part.inc", INC)])
tar("ok_wrapped", [member("room/", kind=tarfile.DIRTYPE), member("room/room.pov", POV),
                   member("room/part.inc", INC)])
tar("ok_scene_among_many", [member("scene.pov", POV), member("b.pov", POV),
                            member("main.pov", POV)])
tar("ok_main_among_many", [member("a.pov", POV), member("main.pov", POV)])
tar("ok_nested_dirs", [member("a/b/c/d/e/part.inc", INC), member("scene.pov", POV)])
tar("ok_pax_long_name", [member("d" * 120 + "/part.inc", INC), member("scene.pov", POV)],
    tarfile.PAX_FORMAT)
tar("ok_gnu_long_name", [member("e" * 200 + ".inc", INC), member("scene.pov", POV)],
    tarfile.GNU_FORMAT)
tar("ok_empty_file", [member("scene.pov", POV), member("empty.inc", b"")])
tar("ok_setuid_mode", [member("scene.pov", POV, mode=0o7777)])
tar("ok_dir_then_file_inside", [member("x/", kind=tarfile.DIRTYPE), member("x/y.inc", INC),
                                member("scene.pov", POV)])
write("ok_gzip", gzip.compress(tar_bytes([member("scene.pov", POV)]), mtime=0))

# Refused: names.
tar("bad_dotdot", [member("scene.pov", POV), member("../evil.pov", POV)])
tar("bad_dotdot_inner", [member("a/../../evil.inc", INC), member("scene.pov", POV)])
tar("bad_dotdot_pax", [member("scene.pov", POV), member("x/" * 60 + "../" * 62 + "e", INC)],
    tarfile.PAX_FORMAT)
tar("bad_absolute", [member("/tmp/evil.pov", POV)])
tar("bad_absolute_dir", [member("/", kind=tarfile.DIRTYPE), member("scene.pov", POV)])
tar("bad_control_char", [member("sce\x01ne.pov", POV)])
tar("bad_newline_name", [member("a\nb.pov", POV)])
tar("bad_name_too_long", [member("n" * 1100 + ".pov", POV)], tarfile.PAX_FORMAT)
tar("bad_file_is_top", [member("./", POV)])
tar("bad_file_is_dot", [member(".", POV)])

# Refused: types.
tar("bad_symlink_abs", [member("scene.pov", POV),
                        member("part.inc", kind=tarfile.SYMTYPE, linkname="/etc/passwd")])
tar("bad_symlink_up", [member("up", kind=tarfile.SYMTYPE, linkname=".."),
                       member("up/evil.pov", POV)])
tar("bad_symlink_pax", [member("scene.pov", POV),
                        member("l", kind=tarfile.SYMTYPE, linkname="x" * 150)],
    tarfile.PAX_FORMAT)
tar("bad_hardlink", [member("scene.pov", POV),
                     member("copy.pov", kind=tarfile.LNKTYPE, linkname="scene.pov")])
tar("bad_hardlink_outside", [member("scene.pov", POV),
                             member("h", kind=tarfile.LNKTYPE, linkname="/etc/passwd")])
tar("bad_chardev", [member("scene.pov", POV),
                    member("null", kind=tarfile.CHRTYPE, devmajor=1, devminor=3)])
tar("bad_blockdev", [member("sda", kind=tarfile.BLKTYPE, devmajor=8, devminor=0)])
tar("bad_fifo", [member("scene.pov", POV), member("pipe", kind=tarfile.FIFOTYPE)])
tar("ok_contiguous", [member("scene.pov", POV, kind=tarfile.CONTTYPE)])
tar("ok_gnu_sparse_type", [member("scene.pov", POV, kind=tarfile.GNUTYPE_SPARSE)],
    tarfile.GNU_FORMAT)

# Refused: limits (the target's: 32 entries, 256 KiB).
tar("limit_entries", [member("f%02d.inc" % i, b"") for i in range(40)] +
    [member("scene.pov", POV)])
big = tar_bytes([member("scene.pov", POV), member("big.inc", b"\0" * (300 << 10))])
write("limit_bytes_gzip", gzip.compress(big, mtime=0))
# A header that declares 1 TiB, with no data after it.
huge = tar_bytes([member("scene.pov", POV)])
ti = tarfile.TarInfo("huge.inc")
ti.size = 1 << 40
ti.mtime = 1700000000
write("limit_declared_huge", huge[:-1024] + ti.tobuf(tarfile.GNU_FORMAT) + b"\0" * 1024)
# Sizes summed over several entries, each under the limit.
write("limit_bytes_sum_gzip", gzip.compress(tar_bytes(
    [member("p%d.inc" % i, b"x" * (100 << 10)) for i in range(3)] + [member("scene.pov", POV)]),
    mtime=0))

# Refused: the main-file rule and clashes.
tar("bad_no_pov", [member("part.inc", INC)])
tar("bad_two_pov", [member("a.pov", POV), member("b.pov", POV)])
tar("bad_pov_is_dir", [member("x.pov/", kind=tarfile.DIRTYPE), member("x.pov/y.inc", INC)])
tar("bad_only_dirs", [member("a/", kind=tarfile.DIRTYPE), member("b/", kind=tarfile.DIRTYPE)])
tar("clash_file_then_dir", [member("a", INC), member("a/b.pov", POV)])
tar("clash_dir_then_file", [member("a/", kind=tarfile.DIRTYPE), member("a/x", INC),
                            member("a", INC), member("scene.pov", POV)])
tar("ok_dup_entries", [member("scene.pov", POV), member("scene.pov", INC)])

# Refused: not a tar, or cut short.
write("not_tar_text", POV)
write("empty", b"")
write("truncated_header", tar_bytes([member("scene.pov", POV)])[:300])
write("truncated_data", tar_bytes([member("scene.pov", POV * 20)])[:700])
write("gzip_garbage", b"\x1f\x8b\x08\x00" + b"\xff" * 60)
