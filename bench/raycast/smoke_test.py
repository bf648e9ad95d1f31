#!/usr/bin/env python3
"""Smoke test of raycast_bench and bench/raycaster.py's tables (ctest bench_raycast_smoke):
runs raycast_bench on the bundled bunny (64x48 rays, one run, every node width it is
given), checks its JSON (our trees and widths agree bit for bit, Embree at both build
qualities with both packet groupings finds the same hits up to a few ties), then writes
raycaster.md from it into a temporary folder.

Usage: smoke_test.py RAYCAST_BENCH SOURCE_DIR"""
import json
import os
import subprocess
import sys
import tempfile


def main():
    exe, src = sys.argv[1], sys.argv[2]
    mesh = os.path.join(src, "scenes", "files", "bunny_npm.obj.gz")
    argv = [exe, mesh, "--width", "64", "--height", "48", "--runs", "1", "--threads", "1,2",
            "--optimize-seconds", "0.2", "--widths", "4,8,2", "--embree-group", "both"]
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"raycast_bench failed ({p.returncode}):\n{p.stderr}")
    r = json.loads(p.stdout)
    widths = list(r["node_widths"])
    assert widths[0] == 4 and 2 in widths, widths  # 4 first: the reference
    for s in r["widths_skipped"]:  # e.g. 8 before the 8-wide layout exists
        print(f"note: node width {s['width']} skipped: {s['message']}")
    n = r["primary_rays"]
    assert n == 64 * 48 and r["primary_hits"] > 0 and r["shadow_rays"] > 0, r
    # Each tree at each width, and in packets of 8 where the width has a packet kernel.
    expect = [f"ours_{t}_w{w}{p}" for w in widths for t in ("sweep", "optimized")
              for p in (("", "_pkt") if w != 2 else ("",))]
    expect += [f"embree_{q}_{m}" for q in ("medium", "high") for m in ("1", "8", "8_4x2")]
    assert r["methods"] == expect, r["methods"]
    for m in expect:
        for th in ("1", "2"):
            for kind in ("primary", "shadow"):
                assert r["mrays"][m][th][kind] > 0, (m, th, kind)
    for key, t in r["trees"].items():
        assert t["primary_node_visits"] > 0 and t["primary_tri_tests"] > 0, (key, t)
    a = r["agreement"]
    for m in expect[1:]:
        e = a[m]
        if m.startswith("ours_"):
            assert e["bitwise_diffs"] == 0 and e["occluded_mismatch"] == 0, (m, e)
        else:  # Embree's test is not watertight: a few ties on shared edges may differ
            bad = e["hit_mismatch"] + e["prim_mismatch"] + e["t_mismatch"] + e["occluded_mismatch"]
            assert bad <= n // 100, (m, e)
    # The tables, as bench/raycaster.py writes them.
    sys.path.insert(0, os.path.join(src, "bench"))
    import raycaster  # noqa: E402
    r["scene"] = "bunny_npm"
    r["width2_sweep"] = r["mrays"]["ours_sweep_w2"]
    r["width2_tree"] = r["trees"]["sweep_w2"]
    # The main run does not measure width 2 (a separate process does): drop it here.
    for t in ("sweep", "optimized"):
        del r["mrays"][f"ours_{t}_w2"], r["trees"][f"{t}_w2"], r["agreement"][f"ours_{t}_w2"]
    r["methods"] = [m for m in r["methods"] if not m.endswith("_w2")]
    r["node_widths"].remove(2)
    raycaster.add_aliases(r)
    args = raycaster.argparse.Namespace(runs=1, optimize_seconds=0.2, widths="4,8",
                                        threads="1,2", embree_quality="both",
                                        embree_group="both", only="bunny_npm", no_extra=False)
    with tempfile.TemporaryDirectory() as out:
        raycaster.write_md([r], args, [], out)
        with open(os.path.join(out, "raycaster.md")) as f:
            md = f.read()
    for needle in ("## Throughput", "ours, job tree", "## Work per ray", "not exposed",
                   "RTC_INTERSECT_CONTEXT_FLAG_COHERENT", "## Embree: packets", "## Agreement"):
        assert needle in md, needle
    print(f"ok: widths {widths}, {len(expect)} methods, job tree "
          f"{raycaster.job_tree(r)[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
