#!/usr/bin/env python3
"""Smoke test of raycast_bench and bench/raycaster.py's tables (ctest bench_raycast_smoke):
runs raycast_bench on the bundled bunny (64x48 rays, one run, every node width it is
given), checks its JSON (our trees and widths agree bit for bit, Embree at both build
qualities with both packet groupings finds the same hits up to a few ties), checks the ray
sample's keys for each --objective (sah, rays, sah-ep: the sample against the bench's own
hits, both trees and every checkpoint priced, tree_used, the kept checkpoint), then writes
raycaster.md from it into a temporary folder.

Usage: smoke_test.py RAYCAST_BENCH SOURCE_DIR"""
import json
import os
import subprocess
import sys
import tempfile


def check_sample(r, objective):
    """The ray sample's keys: the sample matches the bench's own hits at its pixels, both
    trees are priced, every checkpoint is, and tree_used follows the prices."""
    assert r["objective"] == objective, r["objective"]
    s = r["sample"]
    stride = s["stride"]
    assert s["primary_rays"] == (64 // stride) * (48 // stride), s
    assert 0 < s["hits"] <= s["primary_rays"] and s["shadow_rays"] <= s["hits"], s
    # Same camera: the hits agree up to rays grazing an edge (none expected here).
    assert abs(s["hits"] - s["bench_hits"]) <= max(1, s["primary_rays"] // 100), s
    assert s["bench_shadow_rays"] <= s["bench_hits"] and s["seconds"] >= 0, s
    for key in ("start_tree", "optimized_tree"):
        t = r[key]
        assert t["sah"] > 0 and t["ray_cost"]["primary"] > 0, (key, t)
        c = t["ray_cost"]
        assert c["total"] >= c["primary"], (key, c)
    assert abs(r["start_tree"]["sah"] - r["sah_sweep"]) < 1e-3, r["start_tree"]
    assert abs(r["optimized_tree"]["sah"] - r["sah_optimized"]) < 1e-3, r["optimized_tree"]
    st, ot = r["start_tree"]["ray_cost"]["total"], r["optimized_tree"]["ray_cost"]["total"]
    assert r["tree_used"] == ("start" if st < ot else "optimized"), (r["tree_used"], st, ot)
    cks = r["checkpoints"]
    assert cks and cks[0]["batch"] == 0, cks
    assert abs(cks[0]["ray_cost_total"] - st) < 1e-3 * st, (cks[0], st)
    assert all(a["batch"] <= b["batch"] for a, b in zip(cks, cks[1:])), cks
    for c in cks:
        assert c["sah_collapsed"] > 0 and c["ray_cost_total"] > 0 and c["seconds"] >= 0, c
        for k in ("batch", "trace_cost", "trace_collapsed_cost", "ray_cost_primary",
                  "ray_cost_shadow"):
            assert k in c, (k, c)
    # The last checkpoint is on the tree the optimizer returned.
    assert r["optimizer"] and cks[-1]["batch"] == r["optimizer"]["batches"], (cks[-1], r["optimizer"])
    assert r["trace"] and r["trace"][0][0] == 0, r["trace"][:2]
    assert r["checkpoint_seconds"] >= 0, r["checkpoint_seconds"]
    if objective == "rays":  # the cheapest checkpoint is the tree kept
        best = min(c["ray_cost_total"] for c in cks)
        assert r["kept_checkpoint"] is not None, r["kept_checkpoint"]
        assert abs(ot - best) < 1e-3 * best, (ot, best)
        assert r["tree_used"] == "optimized", r["tree_used"]
    else:
        assert r["kept_checkpoint"] is None, r["kept_checkpoint"]
        assert abs(cks[-1]["ray_cost_total"] - ot) < 1e-3 * ot, (cks[-1], ot)
    for m in r["methods"]:
        assert len(r["run_seconds"][m][str(max(int(t) for t in r["mrays"][m]))]["primary"]) \
            == r["runs"], m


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
    check_sample(r, "sah")
    # The other objectives, ours only: the sample, the checkpoints and the kept tree.
    for objective in ("rays", "sah-ep"):
        p = subprocess.run([exe, mesh, "--width", "64", "--height", "48", "--runs", "1",
                            "--threads", "2", "--optimize-seconds", "0.2", "--widths", "8",
                            "--no-embree", "--objective", objective, "--sample-stride", "4"],
                           capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"raycast_bench --objective {objective} failed ({p.returncode}):\n{p.stderr}")
        check_sample(json.loads(p.stdout), objective)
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
