#!/usr/bin/env python3
"""Writes the seed corpus of the request fuzz target (tests/fuzz/corpus/request/).

One file is one request in the target's line format (see fuzz_request.c):
    METHOD \\n PATH \\n QUERY \\n CONTENT-TYPE \\n IF-NONE-MATCH \\n ACCEPT \\n BODY...
PATH and QUERY are raw, as on the wire (percent escapes undecoded). The seeds cover
every route, the ids at and around their lengths, traversal and %-escapes (%2e, %2f,
%00), every job setting in the query form with values at and past their bounds, and
JSON specs that are valid, out of range, mistyped, duplicated or not JSON at all.
Run once; the files are committed."""
import json
import os

out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "request")
os.makedirs(out, exist_ok=True)

JOB = "0123456789abcdef"
SCENE = "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08"


def write(name, method="GET", path="/", query="", ctype="", inm="", accept="", body=b""):
    if isinstance(body, str):
        body = body.encode()
    head = "\n".join([method, path, query, ctype, inm, accept]) + "\n"
    with open(os.path.join(out, name), "wb") as f:
        f.write(head.encode() + body)


# The routes, as the OpenAPI lists them.
write("healthz", path="/healthz")
write("readyz_head", method="HEAD", path="/readyz")
write("metrics", path="/metrics", accept="text/plain")
write("openapi", path="/v1/openapi.yaml")
write("ui_index", path="/ui/")
write("ui_bare", path="/ui", query="token=t0k")
write("ui_job_token", path="/ui/job.html", query="id=%s&token=abc" % JOB)
write("ui_lib_head", method="HEAD", path="/ui/lib/dygraph.min.js")
write("ui_traversal", path="/ui/lib/%2e%2e/%2E%2e%2fetc/passwd")
write("ui_post", method="POST", path="/ui/job.js", ctype="text/plain", body=b"x")
write("scenes_post_tar", method="POST", path="/v1/scenes", ctype="application/x-tar")
write("scenes_post_gzip", method="POST", path="/v1/scenes", ctype="Application/GZIP; x=1")
write("scene_get", path="/v1/scenes/" + SCENE)
write("scene_get_upper", path="/v1/scenes/" + SCENE.upper())
write("scene_get_short", path="/v1/scenes/" + SCENE[:-1])
write("jobs_list", path="/v1/jobs", query="state=succeeded&limit=10&cursor=" + JOB)
write("jobs_list_states", path="/v1/jobs",
      query="state=cancel_requested&state=Succeeded&state=canceled%20&state=cancelled&state=")
write("job_get_wait", path="/v1/jobs/" + JOB, query="wait=30", inm='"3"')
write("job_get_weak_list", path="/v1/jobs/" + JOB, inm=' W/"12", "x", "13"')
write("job_get_star", method="HEAD", path="/v1/jobs/" + JOB, inm="*")
write("job_delete", method="DELETE", path="/v1/jobs/" + JOB)
write("job_report", path="/v1/jobs/%s/report" % JOB)
write("job_events", path="/v1/jobs/%s/events" % JOB, accept="text/html, TEXT/Event-Stream;q=1")
write("job_artifact", path="/v1/jobs/%s/artifacts/image.exr" % JOB)
write("job_artifact_escaped", path="/v1/jobs/%s/artifacts/%%70review.png" % JOB)
write("batch_post", method="POST", path="/v1/batches", ctype="application/json",
      body='{"jobs":[{"scene":"bunny"}]}')
write("batch_get", path="/v1/batches/" + JOB)
write("batch_report", path="/v1/batches/%s/report" % JOB)

# Paths that must match nothing (or the fixed path they decode to).
write("traversal_dotdot", path="/v1/jobs/%s/artifacts/../../../etc/passwd" % JOB)
write("traversal_escaped", path="/v1/jobs/%s/artifacts/%%2e%%2e%%2fjob.db" % JOB)
write("traversal_nul", path="/v1/jobs/%s/artifacts/report.json%%00.png" % JOB)
write("artifact_dotfile", path="/v1/jobs/%s/artifacts/.hidden" % JOB)
write("artifact_64", path="/v1/jobs/%s/artifacts/%s" % (JOB, "a" * 64))
write("job_trailing_slash", path="/v1/jobs/%s/" % JOB)
write("job_id_long", path="/v1/jobs/%s0" % JOB)
write("job_id_upper", path="/v1/jobs/0123456789ABCDEF")
write("job_id_escaped_slash", path="/v1/jobs/%s%%2Freport" % JOB)
write("double_slash", path="//v1/jobs")
write("escaped_fixed", method="PUT", path="/%68ealthz")
write("bad_escapes", method="get", path="/v1/jobs%zz%4%")
write("batch_events", path="/v1/batches/%s/events" % JOB)

# One-shot submissions: settings in the query.
write("oneshot_readme", method="POST", path="/v1/jobs", ctype="text/x-povray",
      query="width=320&height=240&time_limit=2&reference=povray", body="mesh2 { }\n")
write("query_every_key", method="POST", path="/v1/jobs", ctype="text/x-povray",
      query="width=16384&height=1&threads=1024&builder=binned&bins=256&ct=1e-300&ci=1e6"
            "&optimize=0&select=random&batch=1&converge=1000000&seed=9007199254740992"
            "&collapse=false&max_leaf=64&time_limit=86400&max_batches=100000000"
            "&target_cost=1e300&wall_seconds=604800&reference=none&priority=100")
write("query_out_of_range", method="POST", path="/v1/jobs",
      query="width=0&height=16385&bins=1&ct=0&batch=1.0000001&seed=9007199254740993"
            "&max_leaf=65&priority=-1&time_limit=inf&target_cost=nan&wall_seconds=1e400")
write("query_forms", method="POST", path="/v1/jobs",
      query="width=0640&height=+480&bins=0x10&ct=%33&ci=2.&batch=1e-2&priority=5e1"
            "&builder=Sweep&select=&optimize=yes&unknown=1&scene=bunny&&=&width")
write("query_plus_space", method="POST", path="/v1/jobs",
      query="builder=+sweep&select=area+&reference=povray%20&ct=%2B3&ci=-0")
write("query_uint_edges", path="/v1/jobs",
      query="limit=0&limit=1000&limit=1001&wait=18446744073709551615&wait=9999999999999999999"
            "&wait=10000000000000000000&cursor=%00")

# JSON job specs (POST /v1/jobs).
full = {"scene": SCENE, "render": {"width": 640, "height": 480, "threads": 0},
        "bvh": {"builder": "sweep", "bins": 32, "ct": 3, "ci": 2, "optimize": True,
                "select": "combined", "batch": 0.01, "converge": 20, "seed": 1,
                "collapse": True, "max_leaf": 8},
        "limits": {"time_limit": 10, "max_batches": 0, "target_cost": 0, "wall_seconds": 600},
        "reference": "povray", "priority": 50}
J = dict(method="POST", path="/v1/jobs", ctype="application/json")
write("spec_full", body=json.dumps(full), **J)
write("spec_readme", body='{"scene":"%s","render":{"width":160,"height":120},"bvh":'
      '{"converge":0},"limits":{"time_limit":30}}' % SCENE, **J)
write("spec_bundled_name", body='{"scene":"bunny_npm"}', **J)
write("spec_no_scene", body='{"render":{"width":1}}', **J)
write("spec_bad_scene", body='{"scene":"../etc/passwd"}', **J)
write("spec_scene_65", body='{"scene":"%s0"}' % SCENE, **J)
write("spec_wrong_types", body='{"scene":"a","render":{"width":"640"},"bvh":{"optimize":1}}', **J)
write("spec_group_not_object", body='{"scene":"a","bvh":[1]}', **J)
write("spec_unknown_member", body='{"scene":"a","limits":{"cpu":1}}', **J)
write("spec_duplicate", body='{"scene":"a","scene":"b"}', **J)
write("spec_numbers", body='{"scene":"a","bvh":{"ct":1e-320,"ci":1E6,"batch":1.0,'
      '"seed":9007199254740992,"bins":32.0},"limits":{"time_limit":-0.0,"target_cost":1e300}}',
      **J)
write("spec_overflow", body='{"scene":"a","limits":{"target_cost":1e400}}', **J)
write("spec_big_integer", body='{"scene":"a","bvh":{"seed":123456789012345678901234567890}}',
      **J)
write("spec_fraction_int", body='{"scene":"a","render":{"width":640.5},"priority":1e1}', **J)
write("spec_unicode", body='{"scene":"a\\u00e9","reference":"povray\\u0000"}', **J)
write("spec_array", body="[]", **J)
write("spec_nested_deep", body="[" * 300 + "]" * 300, **J)
write("spec_truncated", body='{"scene":"a","render":{', **J)
write("spec_empty", body="", **J)
write("spec_nul_inside", body=b'{"scene":"a"}\x00{}', **J)
