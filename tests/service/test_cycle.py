"""bvhoptd: the whole job cycle, the job list, ETags, health and metrics, and the
OpenAPI document against the routes the daemon serves.

Usage: python3 test_cycle.py PATH/TO/bvhoptd SOURCE_DIR"""
import hashlib
import os
import re
import struct
import sys
import unittest
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, is_problem, job_id_of, small_spec  # noqa: E402

PHASES = ("parsing", "building", "optimizing", "collapsing", "rendering", "encoding",
          "reference", "comparing", "reporting")
CONTENT_TYPES = {"image.exr": "image/x-exr", "preview.png": "image/png",
                 "report.json": "application/json", "convergence.json": "application/json"}


def pov_bytes(name="a_flat_mesh2_shadows"):
    with open(os.path.join(daemon.SRC, "scenes", "files", name + ".pov"), "rb") as f:
        return f.read()


def png_size(data):
    assert data[:8] == daemon.PNG_MAGIC, f"not a PNG: {data[:16]!r}"
    assert data[12:16] == b"IHDR", "PNG without IHDR first"
    return struct.unpack(">II", data[16:24])


def exr_size(data):
    """Width and height from the dataWindow attribute of an OpenEXR header."""
    assert data[:4] == daemon.EXR_MAGIC, f"not an OpenEXR file: {data[:16]!r}"
    pos = 8
    while pos < len(data) and data[pos] != 0:
        end = data.index(b"\0", pos)
        name = data[pos:end].decode()
        tend = data.index(b"\0", end + 1)
        (size,) = struct.unpack("<i", data[tend + 1:tend + 5])
        value = data[tend + 5:tend + 5 + size]
        if name == "dataWindow":
            x0, y0, x1, y1 = struct.unpack("<iiii", value)
            return x1 - x0 + 1, y1 - y0 + 1
        pos = tend + 5 + size
    raise AssertionError("OpenEXR header without dataWindow")


class JobCycle(unittest.TestCase):
    """Upload, submit, run, report, artifacts, one-shot."""

    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=2).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def check_artifacts(self, job, width, height):
        arts = daemon.artifacts_of(job)
        self.assertIsNotNone(arts, f"job has no artifacts list: {job}")
        for name in ("image.exr", "preview.png", "report.json"):
            self.assertIn(name, arts, f"artifact {name} not listed: {sorted(arts)}")
        for name, a in arts.items():
            url = a.get("url")
            self.assertEqual(url, f"/v1/jobs/{job['id']}/artifacts/{name}")
            r = self.d.get(url)
            self.assertEqual(r.status, 200, f"GET {url}: {r!r}")
            if name in CONTENT_TYPES:
                self.assertEqual(r.content_type, CONTENT_TYPES[name], f"GET {url}")
            self.assertEqual(len(r.body), a["bytes"], f"{name}: body length vs listed bytes")
            self.assertEqual(int(r.header("content-length")), a["bytes"], f"{name}: Content-Length")
            self.assertEqual(hashlib.sha256(r.body).hexdigest(), a["sha256"], f"{name}: sha256")
            if name == "image.exr":
                self.assertEqual(r.body[:4], daemon.EXR_MAGIC)
                self.assertEqual(exr_size(r.body), (width, height))
            if name == "preview.png":
                self.assertEqual(png_size(r.body), (width, height))
        return arts

    def test_full_cycle(self):
        pov = pov_bytes()
        r = self.d.request("POST", "/v1/scenes", body=pov,
                           headers={"Content-Type": "text/x-povray"})
        self.assertEqual(r.status, 201, r)
        scene = r.json()
        self.assertEqual(scene["scene_id"], hashlib.sha256(pov).hexdigest())
        self.assertEqual(scene["files"], 1)
        self.assertEqual(scene["bytes"], len(pov))
        self.assertEqual(scene["main_file"], "scene.pov")
        self.assertFalse(scene.get("existed", False))

        r2 = self.d.request("POST", "/v1/scenes", body=pov,
                            headers={"Content-Type": "text/x-povray"})
        self.assertEqual(r2.status, 200, r2)
        self.assertEqual(r2.json()["scene_id"], scene["scene_id"])
        self.assertTrue(r2.json().get("existed", True))

        spec = small_spec(scene=scene["scene_id"], width=64, height=48, time_limit=0.5)
        spec["bvh"] = {"seed": 3}
        r = self.d.submit(spec)
        jid = job_id_of(r)
        self.assertEqual(urllib.parse.urlsplit(r.header("location")).path, "/v1/jobs/" + jid)
        self.assertIn(r.json()["state"], ("queued", "running"))

        job = self.d.wait_state(jid, "succeeded", timeout=60)
        self.assertEqual(job["attempt"], 1)
        self.assertEqual(job["spec"]["scene"], scene["scene_id"])
        self.assertEqual(job["spec"]["render"]["width"], 64)
        self.assertEqual(job["spec"]["bvh"]["seed"], 3)

        r = self.d.get(f"/v1/jobs/{jid}/report")
        self.assertEqual(r.status, 200, r)
        self.assertEqual(r.content_type, "application/json")
        report = r.json()
        self.check_report(report, spec)

        arts = self.check_artifacts(job, 64, 48)
        # The report artifact is the report the /report route serves.
        rep_art = self.d.get(arts["report.json"]["url"]).json()
        self.assertEqual(rep_art, report)
        self.assertIn("convergence.json", arts)
        conv = self.d.get(arts["convergence.json"]["url"]).json()
        self.check_convergence(conv)
        self.assertEqual(conv["points"][-1][3], report["optimizer"]["series"][-1][3])

    def check_report(self, report, spec):
        # phases: every pipeline phase in order, "run" with seconds or "skipped" with why
        phases = report.get("phases")
        self.assertIsInstance(phases, list, f"report without phases: {sorted(report)}")
        self.assertEqual([p["name"] for p in phases], list(PHASES))
        phases = {p["name"]: p for p in phases}
        for name in ("parsing", "building", "optimizing", "collapsing", "rendering",
                     "encoding"):
            p = phases[name]
            self.assertEqual(p.get("status"), "run", f"phase {name}: {p}")
            self.assertGreaterEqual(p.get("seconds", -1), 0, f"phase {name}: {p}")
        for name in ("reference", "comparing"):  # no reference was asked for
            self.assertEqual(phases[name].get("status"), "skipped", f"{name}: {phases[name]}")
            self.assertTrue(phases[name].get("reason"), f"skipped {name} without a reason")
        run_seconds = sum(p.get("seconds", 0) for p in phases.values())
        self.assertLessEqual(run_seconds, report["total_seconds"] + 1e-3)
        # spec echo (canonical form: every member present)
        echo = report.get("spec")
        self.assertIsInstance(echo, dict, "report without the spec")
        self.assertEqual(echo["scene"], spec["scene"])
        self.assertEqual(echo["render"]["width"], spec["render"]["width"])
        self.assertEqual(echo["render"]["height"], spec["render"]["height"])
        self.assertEqual(echo["limits"]["time_limit"], spec["limits"]["time_limit"])
        self.assertEqual(echo["bvh"]["seed"], spec["bvh"]["seed"])
        self.assertEqual(echo["bvh"]["builder"], "sweep")  # a default, echoed
        self.assertEqual(report["scene"]["triangles"], 20, "a_flat_mesh2_shadows: 20 triangles")
        # tree statistics before and after
        bvh = report["bvh"]
        before, after = bvh["before"], bvh["after"]
        for t in (before, after):
            for k in ("sah_cost", "sah_cost_one_per_leaf", "nodes", "leaves", "depth"):
                self.assertIsInstance(t.get(k), (int, float), f"tree stats without {k}: {t}")
        self.assertEqual(before["nodes"], 2 * before["leaves"] - 1, "binary tree node count")
        self.assertLessEqual(after["sah_cost"], before["sah_cost"] + 1e-9, "cost rose")
        self.assertLessEqual(after["leaves"], before["leaves"])
        opt = report["optimizer"]
        # the optimizer's costs are in the leaf policy, like the trees' sah_cost
        self.assertAlmostEqual(opt["sah_cost_before"], before["sah_cost"], places=9)
        self.assertAlmostEqual(opt["sah_cost_after"], after["sah_cost"], places=9)
        self.assertLessEqual(opt["sah_cost_after"], opt["sah_cost_before"] + 1e-12)
        # convergence series
        self.assertEqual(opt["series_columns"][:4], ["seconds", "batch", "cost", "best_cost"])
        self.check_convergence(opt["series"])
        first = opt["series"][0]
        self.assertAlmostEqual(first[2], before["sah_cost_one_per_leaf"], places=9,
                               msg="the series starts at the built tree's cost")

    def check_convergence(self, conv):
        samples = conv.get("points") if isinstance(conv, dict) else conv
        self.assertIsInstance(samples, list, f"convergence is not a series: {conv!r:.200}")
        self.assertGreater(len(samples), 0, "empty convergence series")
        last_t, last_batch, last_best = -1.0, -1, float("inf")
        for s in samples:
            t, batch, cost, best = s[:4]
            self.assertGreaterEqual(t, last_t, "convergence time goes back")
            self.assertGreater(batch, last_batch, "batch numbers not increasing")
            self.assertLessEqual(best, last_best + 1e-12, "best cost rose")
            self.assertLessEqual(best, cost + 1e-12, "best cost above the cost")
            last_t, last_batch, last_best = t, batch, best

    def test_one_shot(self):
        pov = pov_bytes("demo_gem_trio")
        r = self.d.request("POST", "/v1/jobs?width=32&height=24&time_limit=0.2&seed=7&priority=60",
                           body=pov, headers={"Content-Type": "text/x-povray"})
        self.assertEqual(r.status, 202, r)
        jid = job_id_of(r)
        job = self.d.wait_state(jid, "succeeded", timeout=60)
        self.assertEqual(job["spec"]["render"], {"width": 32, "height": 24, "threads": 0,
                                                  "intersect": "watertight"})
        self.assertEqual(job["spec"]["limits"]["time_limit"], 0.2)
        self.assertEqual(job["spec"]["bvh"]["seed"], 7)
        self.assertEqual(job["priority"], 60)
        # the scene was stored as POST /v1/scenes would have
        self.assertEqual(job["spec"]["scene"], hashlib.sha256(pov).hexdigest())
        r = self.d.request("POST", "/v1/scenes", body=pov,
                           headers={"Content-Type": "text/x-povray"})
        self.assertEqual(r.status, 200, f"one-shot scene not stored: {r!r}")
        self.check_artifacts(job, 32, 24)
        # an unknown query parameter is rejected, naming it
        r = self.d.request("POST", "/v1/jobs?width=32&colour=red", body=pov,
                           headers={"Content-Type": "text/x-povray"})
        self.assertIn(r.status, (400, 422), r)
        self.assertTrue(is_problem(r), r)
        self.assertIn("colour", r.json().get("detail", ""))

    def test_report_before_finish_is_409(self):
        jid = self.d.submit_id(daemon.long_spec(seconds=5))
        r = self.d.get(f"/v1/jobs/{jid}/report")
        self.assertEqual(r.status, 409, r)
        self.assertTrue(is_problem(r), r)
        self.assertTrue(r.json()["type"].endswith("not-finished"), r)
        self.assertIn(self.d.request("DELETE", "/v1/jobs/" + jid).status, (200, 202))
        self.d.wait_state(jid, "canceled", timeout=30)
        r = self.d.get(f"/v1/jobs/{jid}/report")
        self.assertEqual(r.status, 409, r)
        self.assertTrue(r.json()["type"].endswith("job-canceled"), r)


PROM_NAME = r"[a-zA-Z_:][a-zA-Z0-9_:]*"
PROM_LABEL = r'[a-zA-Z_][a-zA-Z0-9_]*="(?:[^"\\\n]|\\[\\"n])*"'
PROM_VALUE = r"(?:[-+]?(?:[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?|[0-9]+\.)|[-+]?Inf|NaN)"
PROM_SAMPLE = re.compile(rf"^({PROM_NAME})(\{{(?:{PROM_LABEL}(?:,{PROM_LABEL})*,?)?\}})? "
                         rf"({PROM_VALUE})(?: -?[0-9]+)?$")
PROM_HELP = re.compile(rf"^# HELP ({PROM_NAME}) .*$")
PROM_TYPE = re.compile(rf"^# TYPE ({PROM_NAME}) (counter|gauge|histogram|summary|untyped)$")


def parse_metrics(text):
    """{family: type}, {family: help}, [(name, labels dict, value)]; raises on any line
    outside the text exposition format."""
    types, helps, samples = {}, {}, []
    for n, line in enumerate(text.split("\n"), 1):
        if line == "":
            continue
        if line.startswith("#"):
            m = PROM_HELP.match(line) or PROM_TYPE.match(line)
            if line.startswith("# HELP "):
                assert PROM_HELP.match(line), f"metrics line {n}: bad HELP: {line!r}"
                helps[PROM_HELP.match(line).group(1)] = line
            elif line.startswith("# TYPE "):
                assert PROM_TYPE.match(line), f"metrics line {n}: bad TYPE: {line!r}"
                name = PROM_TYPE.match(line).group(1)
                assert name not in types, f"metrics line {n}: second TYPE for {name}"
                types[name] = PROM_TYPE.match(line).group(2)
            continue
        m = PROM_SAMPLE.match(line)
        assert m, f"metrics line {n} is not in the exposition format: {line!r}"
        labels = dict(re.findall(r'([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)"', m.group(2) or ""))
        samples.append((m.group(1), labels, float(m.group(3))))
    return types, helps, samples


def family_of(name, types):
    if name in types:
        return name
    for suffix in ("_bucket", "_sum", "_count", "_total", "_created"):
        if name.endswith(suffix) and name[: -len(suffix)] in types:
            return name[: -len(suffix)]
    return None


class ListEtagMetrics(unittest.TestCase):
    """A daemon without workers: jobs stay queued, so the list, the ETags and the gauges
    are exact."""

    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=0).start()
        cls.ids = [cls.d.submit_id(small_spec(time_limit=0.2 + 0.1 * i)) for i in range(7)]
        cls.canceled = cls.ids[1], cls.ids[4]
        for jid in cls.canceled:
            r = cls.d.request("DELETE", "/v1/jobs/" + jid)
            assert r.status == 200, f"DELETE queued job: {r!r}"

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def test_keyset_pagination(self):
        jobs, pages = self.d.list_all("limit=3")
        got = [j["id"] for j in jobs]
        self.assertEqual(got, self.ids, "pages in submission order, no gap, no duplicate")
        self.assertEqual(pages, 3)
        seqs = [j["seq"] for j in jobs]  # the store's submission sequence, not the clock
        self.assertTrue(all(a < b for a, b in zip(seqs, seqs[1:])), seqs)
        # the last page says it is the last
        r = self.d.get("/v1/jobs?limit=7")
        self.assertEqual([j["id"] for j in r.json()["jobs"]], self.ids)
        self.assertIsNone(r.json()["next_cursor"])

    def test_state_filter(self):
        queued, _ = self.d.list_all("state=queued&limit=3")
        self.assertEqual([j["id"] for j in queued],
                         [i for i in self.ids if i not in self.canceled])
        self.assertTrue(all(j["state"] == "queued" for j in queued))
        canceled, pages = self.d.list_all("state=canceled&limit=3")
        self.assertEqual([j["id"] for j in canceled], list(self.canceled))
        self.assertEqual(pages, 1)
        running, _ = self.d.list_all("state=running")
        self.assertEqual(running, [])

    def test_list_bad_parameters(self):
        for q in ("limit=0", "limit=1001", "limit=x", "state=sleeping", "cursor=notacursor"):
            r = self.d.get("/v1/jobs?" + q)
            self.assertEqual(r.status, 400, f"GET /v1/jobs?{q}: {r!r}")
            self.assertTrue(is_problem(r), r)

    def test_etag_304_retry_after(self):
        jid = self.ids[0]
        r = self.d.get("/v1/jobs/" + jid)
        self.assertEqual(r.status, 200)
        etag = r.header("etag")
        self.assertRegex(etag or "", r'^(W/)?"[^"]+"$')
        self.assertEqual(etag, f'"{r.json()["version"]}"')
        self.assertRegex(r.header("retry-after") or "", r"^[0-9]+$", "queued job: Retry-After")
        r2 = self.d.get("/v1/jobs/" + jid, headers={"If-None-Match": etag})
        self.assertEqual(r2.status, 304, r2)
        self.assertEqual(r2.body, b"")
        self.assertEqual(r2.header("etag"), etag)
        r3 = self.d.get("/v1/jobs/" + jid, headers={"If-None-Match": '"999999"'})
        self.assertEqual(r3.status, 200)
        # a terminal job: no Retry-After, and a changed version means a new ETag
        c = self.canceled[0]
        r4 = self.d.get("/v1/jobs/" + c)
        self.assertEqual(r4.json()["state"], "canceled")
        self.assertIsNone(r4.header("retry-after"), "terminal job with Retry-After")
        self.assertNotEqual(r4.header("etag"), '"1"', "cancel did not bump the version")

    def test_health_ready(self):
        r = self.d.get("/healthz")
        self.assertEqual((r.status, r.json().get("status")), (200, "ok"))
        r = self.d.get("/readyz")
        self.assertEqual(r.status, 200, r)
        self.assertEqual(r.json().get("status"), "ready")
        self.assertEqual(r.json().get("workers"), 0)

    def test_metrics(self):
        for _ in range(3):
            self.d.get("/v1/jobs/" + self.ids[0])
        r = self.d.get("/metrics")
        self.assertEqual(r.status, 200)
        self.assertEqual(r.content_type, "text/plain")
        self.assertIn("version=0.0.4", r.header("content-type"))
        text = r.body.decode("utf-8")
        self.assertTrue(text.endswith("\n"), "metrics must end with a newline")
        types, helps, samples = parse_metrics(text)
        self.assertGreater(len(samples), 0)
        for name, labels, _ in samples:
            fam = family_of(name, types)
            self.assertIsNotNone(fam, f"sample {name} without a TYPE line")
            self.assertIn(fam, helps, f"family {fam} without a HELP line")
            for k, v in labels.items():
                self.assertNotRegex(v, r"^[0-9a-f]{16}$", f"{name}{{{k}={v}}}: a job id label?")
        for jid in self.ids:
            self.assertNotIn(jid, text, "a job id in the metrics")
        gauge = {lab.get("state"): v for n, lab, v in samples if n == "bvhoptd_jobs"}
        self.assertEqual(types.get("bvhoptd_jobs"), "gauge")
        self.assertEqual(gauge.get("queued"), 5.0, gauge)
        self.assertEqual(gauge.get("canceled"), 2.0, gauge)
        self.assertEqual(gauge.get("running", 0.0), 0.0, gauge)
        workers = [v for n, _, v in samples if n == "bvhoptd_workers"]
        self.assertEqual(workers, [0.0])
        # histogram consistency: buckets cumulative, +Inf bucket == _count
        hist = "bvhoptd_http_request_duration_seconds"
        self.assertEqual(types.get(hist), "histogram")
        buckets = [(lab["le"], v) for n, lab, v in samples if n == hist + "_bucket"]
        self.assertGreater(len(buckets), 1)
        self.assertEqual(buckets[-1][0], "+Inf")
        vals = [v for _, v in buckets]
        self.assertEqual(vals, sorted(vals), "histogram buckets not cumulative")
        count = [v for n, _, v in samples if n == hist + "_count"]
        self.assertEqual(count, [vals[-1]])
        self.assertGreaterEqual(count[0], 3 + 7 + 2)
        codes = {lab.get("code"): v for n, lab, v in samples
                 if n == "bvhoptd_http_requests_total"}
        self.assertGreaterEqual(codes.get("202", 0), 7, codes)


def yaml_paths(text):
    """{path: set of methods} from the `paths:` section of an OpenAPI YAML document
    (block style, two-space indentation, as service/openapi.yaml is written)."""
    paths, cur, inside = {}, None, False
    for line in text.split("\n"):
        if re.match(r"^\S", line):
            inside = line.rstrip() == "paths:"
            continue
        if not inside:
            continue
        m = re.match(r"""^  (?P<q>["']?)(/[^"':]*)(?P=q):\s*$""", line)
        if m:
            cur = m.group(2)
            paths[cur] = set()
            continue
        m = re.match(r"^    (get|put|post|delete|patch|head|options|trace):", line)
        if m and cur:
            paths[cur].add(m.group(1).upper())
    return paths


# The routes of the design notes (service-design.md); batches are checked only when the
# daemon serves them.
KNOWN = {"/healthz": {"GET"}, "/readyz": {"GET"}, "/metrics": {"GET"},
         "/v1/openapi.yaml": {"GET"}, "/v1/scenes": {"POST"}, "/v1/jobs": {"GET", "POST"},
         "/v1/jobs/{id}": {"GET", "DELETE"}, "/v1/jobs/{id}/report": {"GET"},
         "/v1/jobs/{id}/events": {"GET"}, "/v1/jobs/{id}/artifacts/{name}": {"GET"}}
OPTIONAL = {"/v1/batches": {"POST"}, "/v1/batches/{id}": {"GET"},
            "/v1/batches/{id}/report": {"GET"}, "/ui/": {"GET"}}


class OpenApi(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=1).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def concrete(self, template):
        return (template.replace("{id}", "0123456789abcdef")
                .replace("{scene_id}", "0123456789abcdef" * 4)
                .replace("{name}", "image.exr"))

    def test_served_and_same_as_repo(self):
        r = self.d.get("/v1/openapi.yaml")
        self.assertEqual(r.status, 200)
        self.assertIn(r.content_type, ("application/yaml", "application/x-yaml", "text/yaml"))
        with open(os.path.join(daemon.SRC, "service", "openapi.yaml"), "rb") as f:
            self.assertEqual(r.body, f.read(), "served spec differs from service/openapi.yaml")

    def test_every_documented_route_is_routed(self):
        spec = yaml_paths(self.d.get("/v1/openapi.yaml").body.decode())
        self.assertGreater(len(spec), 5)
        # a path nobody routes: 404, and another method there is still 404 (not 405)
        for m in ("GET", "PATCH"):
            r = self.d.request(m, "/v1/no-such-route")
            self.assertEqual(r.status, 404, f"{m} unknown route: {r!r}")
            self.assertTrue(is_problem(r), r)
        for template, methods in spec.items():
            path = self.concrete(template)
            # another method on a routed path is 405 with Allow naming the documented ones
            r = self.d.request("PATCH", path, body=b"", headers={"Content-Type": "text/plain"})
            self.assertEqual(r.status, 405, f"PATCH {path}: {r!r}")
            self.assertTrue(is_problem(r), r)
            allow = {a.strip().upper() for a in (r.header("allow") or "").split(",") if a.strip()}
            self.assertTrue(methods <= allow, f"{template}: Allow {allow} vs documented {methods}")
            self.assertTrue(allow - {"HEAD", "OPTIONS"} <= methods,
                            f"{template}: routed methods {allow} not all documented ({methods})")
            for m in methods:
                body = None
                hdrs = {}
                if m == "POST":
                    body, hdrs = b"{}", {"Content-Type": "application/json"}
                r = self.d.request(m, path, body=body, headers=hdrs)
                self.assertNotEqual(r.status, 405, f"{m} {path}: documented but 405")
                self.assertLess(r.status, 500, f"{m} {path}: {r!r}")
                if r.status >= 400:
                    self.assertTrue(is_problem(r), f"{m} {path}: {r!r}")
                    self.assertNotEqual(r.json().get("type", "").rsplit(":", 1)[-1],
                                        "method-not-allowed")

    def test_no_route_missing_from_the_spec(self):
        spec = yaml_paths(self.d.get("/v1/openapi.yaml").body.decode())
        for template, methods in KNOWN.items():
            self.assertIn(template, spec, f"{template} not in openapi.yaml")
            self.assertTrue(methods <= spec[template], f"{template}: {spec[template]}")
        for template, methods in OPTIONAL.items():
            r = self.d.request("PATCH", self.concrete(template))
            routed = r.status == 405
            self.assertEqual(routed, template in spec,
                             f"{template}: routed={routed} but documented={template in spec}")

    def test_location_of_uploaded_scene_is_routed(self):
        pov = pov_bytes("render_no_shadow_lights")
        r = self.d.request("POST", "/v1/scenes", body=pov,
                           headers={"Content-Type": "text/x-povray"})
        self.assertEqual(r.status, 201, r)
        loc = r.header("location")
        self.assertIsNotNone(loc, "201 without Location")
        self.assertEqual(urllib.parse.urlsplit(loc).path,
                         "/v1/scenes/" + hashlib.sha256(pov).hexdigest())
        r2 = self.d.get(urllib.parse.urlsplit(loc).path)
        self.assertEqual(r2.status, 200, f"201 Location {loc}: {r2!r}")
        self.assertEqual(r2.json()["scene_id"], r.json()["scene_id"])
        self.assertEqual(r2.json()["main_file"], "scene.pov")
        for bad in ("0123456789abcdef" * 4, "ABCDEF" * 10 + "abcd", "..%2f..%2fjobs.db"):
            r3 = self.d.get("/v1/scenes/" + bad)
            self.assertEqual(r3.status, 404, f"GET /v1/scenes/{bad}: {r3!r}")
            self.assertTrue(is_problem(r3), r3)

if __name__ == "__main__":
    daemon.run_tests()
