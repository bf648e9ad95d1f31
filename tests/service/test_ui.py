#!/usr/bin/env python3
"""The dashboard under /ui/ in a real headless Chromium, against a daemon with a token.

A daemon runs a job with a POV-Ray reference (so reference.png and diff.png exist) and a
batch of two jobs to the end. Over plain HTTP: /ui/ is refused without the token like the
API; ?token= is traded for an HttpOnly cookie by a 303 that drops it from the address; the
cookie reads (GET) but never writes (POST, DELETE); the security headers; GET/HEAD only;
unknown and traversing paths 404; the PNG artifacts are PNGs of the render's size. Then
Chromium (--dump-dom, --screenshot) loads the job list (one row per job, with its state),
the job page (dygraphs' canvases in both plots, every image loaded, the verdict) and the
batch page (one verdict row per job, linking to the job pages), and the pages without the
token (refused). Screenshots go to ui_screenshots/ beside bvhoptd in the build folder.

Exits 77 (skipped) without chromium or povray, unless CI=true (then it fails: CI installs
both from .ci/packages.txt)."""
import html.parser
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from chromium_cdp import Cdp  # noqa: E402
from daemon import PNG_MAGIC, Daemon, is_problem, long_spec, small_spec  # noqa: E402

TOKEN = "ui-test-token-0123456789"
BUDGET_MS = 5000  # Chromium's virtual time for the page's scripts and fetches


def chromium_path():
    for name in ("chromium", "chromium-browser"):
        p = shutil.which(name)
        if p:
            return p
    return None


def in_ci():
    return os.environ.get("CI") in ("true", "1")


class Dom(html.parser.HTMLParser):
    """Elements of a dumped DOM: (tag, attrs, ancestors' ids, text) in document order."""

    VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta",
            "source", "track", "wbr"}

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.elements = []
        self.stack = []  # [(tag, element index)]
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        ids = [self.elements[i]["attrs"].get("id") for _, i in self.stack]
        self.elements.append({"tag": tag, "attrs": a, "within": [x for x in ids if x],
                              "text": ""})
        if tag not in self.VOID:
            self.stack.append((tag, len(self.elements) - 1))

    def handle_endtag(self, tag):
        for k in range(len(self.stack) - 1, -1, -1):
            if self.stack[k][0] == tag:
                del self.stack[k:]
                return

    def handle_data(self, data):
        for _, i in self.stack:
            self.elements[i]["text"] += data

    def find(self, tag=None, within=None, **attrs):
        out = []
        for e in self.elements:
            if tag and e["tag"] != tag:
                continue
            if within and within not in e["within"]:
                continue
            if all(e["attrs"].get(k.replace("_", "-")) == v for k, v in attrs.items()):
                out.append(e)
        return out

    def has_class(self, e, cls):
        return cls in (e["attrs"].get("class") or "").split()


def png_size(data):
    assert data[:8] == PNG_MAGIC, f"not a PNG: {data[:16]!r}"
    return struct.unpack(">II", data[16:24])


class Ui(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.chromium = chromium_path()
        cls.d = Daemon(workers=1, tokens=[TOKEN]).start()
        try:
            d = cls.d
            cls.ref_job = d.submit_id(small_spec(width=64, height=48, time_limit=0.3,
                                                 reference="povray"))
            r = d.request("POST", "/v1/batches", body={"jobs": [
                {"name": "first", "spec": small_spec(time_limit=0.2)},
                {"name": "second", "spec": small_spec(time_limit=0.21)}]})
            assert r.status == 202, r
            cls.batch = r.json()["id"]
            cls.batch_jobs = [j["id"] for j in r.json()["jobs"]]
            for jid in [cls.ref_job] + cls.batch_jobs:
                job = d.wait_state(jid, daemon.TERMINAL, timeout=60)
                assert job["state"] == "succeeded", job
            cls.shots = os.path.join(os.path.dirname(daemon.EXE), "ui_screenshots")
            os.makedirs(cls.shots, exist_ok=True)
        except BaseException:
            cls.d.close()
            raise

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def url(self, path):
        return f"http://127.0.0.1:{self.d.port}{path}"

    def browse(self, path, screenshot=None, token=True):
        """Chromium on a fresh profile: the dumped DOM of path (with ?token= when token),
        and a screenshot when asked."""
        if token:
            path += ("&" if "?" in path else "?") + "token=" + TOKEN
        profile = tempfile.mkdtemp(prefix="bvhopt-ui-chromium-")
        base = [self.chromium, "--headless", "--no-sandbox", "--disable-gpu",
                "--disable-dev-shm-usage",
                f"--user-data-dir={profile}", "--no-first-run", "--no-default-browser-check",
                "--disable-background-networking", "--disable-component-update",
                "--disable-extensions", "--disable-sync", f"--virtual-time-budget={BUDGET_MS}",
                "--enable-logging=stderr", "--v=0"]
        try:
            if screenshot:
                out = os.path.join(self.shots, screenshot)
                subprocess.run(base + ["--window-size=1280,900", f"--screenshot={out}",
                                       self.url(path)],
                               capture_output=True, timeout=90, check=True)
                with open(out, "rb") as f:
                    self.assertEqual(f.read(8), PNG_MAGIC, f"screenshot {out}")
            p = subprocess.run(base + ["--dump-dom", self.url(path)], capture_output=True,
                               timeout=90)
            log = p.stderr.decode(errors="replace")
            self.assertEqual(p.returncode, 0, log[-2000:])
            # the page's console: no script error, nothing the policy had to block
            console = [ln for ln in log.splitlines() if ":CONSOLE" in ln]
            self.assertEqual([ln for ln in console if re.search(
                r"Content Security Policy|Uncaught|Error", ln)], [], path)
            return Dom(p.stdout.decode("utf-8", "replace"))
        finally:
            shutil.rmtree(profile, ignore_errors=True)

    # -- HTTP, no browser ------------------------------------------------------------

    def test_auth_like_the_api(self):
        d = self.d
        for path in ("/ui/", "/ui/job.html", "/ui/ui.js", "/ui/lib/dygraph.min.js",
                     "/ui/nope.html", "/v1/jobs"):
            r = d.get(path, auth=False)
            self.assertEqual(r.status, 401, f"{path}: {r!r}")
            self.assertTrue(is_problem(r), r)
        r = d.get("/ui/?token=wrong-token", auth=False)
        self.assertEqual(r.status, 401, r)
        self.assertIsNone(r.header("set-cookie"))

    def test_token_traded_for_a_read_only_cookie(self):
        d = self.d
        path = f"/ui/job.html?id={self.ref_job}&token={TOKEN}"
        r = d.get(path, auth=False)
        self.assertEqual(r.status, 303, r)
        loc = r.header("location")
        self.assertEqual(loc, f"/ui/job.html?id={self.ref_job}", "the token must leave the URL")
        cookie = r.header("set-cookie")
        m = re.match(r"bvhopt_ui=([0-9a-f]+);", cookie or "")
        self.assertTrue(m, cookie)
        self.assertEqual(bytes.fromhex(m.group(1)).decode(), TOKEN)
        for attr in ("HttpOnly", "SameSite=Strict", "Path=/"):
            self.assertIn(attr, cookie)
        self.assertEqual(r.header("cache-control"), "no-store")
        jar = {"Cookie": f"bvhopt_ui={m.group(1)}"}
        for p in (loc, "/v1/jobs", f"/v1/jobs/{self.ref_job}/report",
                  f"/v1/jobs/{self.ref_job}/artifacts/diff.png", f"/v1/batches/{self.batch}"):
            self.assertEqual(d.get(p, headers=jar, auth=False).status, 200, p)
        # read-only: the cookie never submits, cancels or purges
        r = d.request("POST", "/v1/jobs", body=small_spec(), headers=jar, auth=False)
        self.assertEqual(r.status, 401, r)
        r = d.request("DELETE", f"/v1/jobs/{self.ref_job}?purge=true", headers=jar, auth=False)
        self.assertEqual(r.status, 401, r)
        self.assertEqual(d.job(self.ref_job)["artifacts_expired"], False)
        bad = {"Cookie": "bvhopt_ui=" + ("77" * len(TOKEN))}
        self.assertEqual(d.get("/ui/", headers=bad, auth=False).status, 401)
        self.assertEqual(d.get("/ui/", headers={"Cookie": "bvhopt_ui=zz"}, auth=False).status,
                         401)
        # the access log has the path, never the token (in the query or the cookie)
        with open(d.err_path, "rb") as f:  # the JSON-lines log
            log = f.read()
        self.assertIn(b'"path":"/ui/job.html"', log)
        self.assertNotIn(TOKEN.encode(), log)
        self.assertNotIn(m.group(1).encode(), log)

    def test_headers_methods_and_paths(self):
        d = self.d
        for path, ctype in (("/ui/", "text/html"), ("/ui/index.html", "text/html"),
                            ("/ui/job.html", "text/html"), ("/ui/batch.html", "text/html"),
                            ("/ui/ui.js", "text/javascript"), ("/ui/job.js", "text/javascript"),
                            ("/ui/ui.css", "text/css")):
            r = d.get(path)
            self.assertEqual(r.status, 200, f"{path}: {r!r}")
            self.assertEqual(r.content_type, ctype, path)
            csp = r.header("content-security-policy") or ""
            self.assertIn("script-src 'self'", csp, path)
            self.assertIn("default-src 'none'", csp, path)
            self.assertNotIn("unsafe-inline", csp, path)
            self.assertNotIn("unsafe-eval", csp, path)
            self.assertEqual(r.header("x-content-type-options"), "nosniff", path)
            self.assertEqual(r.header("cache-control"), "no-cache", path)
            if ctype == "text/html":
                self.assertNotRegex(r.body.decode(), r"<script>|<script [^>]*>[^<]|\son\w+=",
                                    f"{path}: inline script")
        r = d.request("HEAD", "/ui/")
        self.assertEqual((r.status, r.body), (200, b""), r)
        r = d.request("POST", "/ui/", body=b"x", headers={"Content-Type": "text/plain"})
        self.assertEqual(r.status, 405, r)
        self.assertEqual(r.header("allow"), "GET, HEAD")
        self.assertEqual(d.request("DELETE", "/ui/job.html").status, 405)
        r = d.get("/ui")
        self.assertEqual((r.status, r.header("location")), (308, "/ui/"), r)
        for path in ("/ui/nope.html", "/ui/lib/", "/ui/lib/dygraph.js", "/ui/../v1/jobs",
                     "/ui/%2e%2e/v1/jobs", "/ui/lib/..%2f..%2f..%2fetc%2fpasswd",
                     "/ui/lib/../../../etc/passwd", "/ui/job.html/", "/ui//index.html",
                     "/ui/.index.html", "/ui/INDEX.HTML", "/ui/" + "a" * 300):
            r = d.get(path)
            self.assertEqual(r.status, 404, f"{path}: {r!r}")
        lib = os.path.join("/usr/share/javascript/dygraphs", "dygraph.min.js")
        r = d.get("/ui/lib/dygraph.min.js")
        if os.path.exists(lib):
            self.assertEqual((r.status, r.content_type), (200, "text/javascript"), r)
            with open(lib, "rb") as f:
                self.assertEqual(r.body, f.read())
        else:
            self.assertEqual(r.status, 404, r)
            self.assertIn("libjs-dygraphs", r.json()["detail"])

    def test_png_artifacts_of_a_comparison(self):
        d = self.d
        names = {a["name"] for a in d.job(self.ref_job)["artifacts"]}
        for name in ("preview.png", "reference.png", "diff.png"):
            self.assertIn(name, names)
            r = d.get(f"/v1/jobs/{self.ref_job}/artifacts/{name}")
            self.assertEqual((r.status, r.content_type), (200, "image/png"), r)
            self.assertEqual(png_size(r.body), (64, 48), name)
        names = {a["name"] for a in d.job(self.batch_jobs[0])["artifacts"]}
        self.assertNotIn("reference.png", names, "no reference asked for, no reference.png")
        self.assertNotIn("diff.png", names)

    # -- in Chromium -----------------------------------------------------------------

    def require_chromium(self):
        if self.chromium is None:
            if in_ci():
                self.fail("chromium is not on PATH and CI=true (CI installs it: "
                          ".ci/packages.txt)")
            self.skipTest("chromium is not installed")

    def test_job_list(self):
        self.require_chromium()
        dom = self.browse("/ui/", screenshot="jobs.png")
        body = dom.find("body")[0]
        self.assertEqual(body["attrs"].get("data-ready"), "1", "the list did not load")
        rows = dom.find("tr", within="jobs")
        rows = [r for r in rows if dom.has_class(r, "job")]
        listed = self.d.list_all()[0]
        self.assertEqual([r["attrs"]["data-id"] for r in rows], [j["id"] for j in listed],
                         "one row per job, in the API's order")
        self.assertEqual([r["attrs"]["data-id"] for r in rows[:3]],
                         [self.ref_job] + self.batch_jobs)
        for r, j in zip(rows, listed):
            self.assertEqual(r["attrs"]["data-state"], j["state"])
            self.assertIn(j["state"], r["text"])
        links = [e["attrs"]["href"] for e in dom.find("a", within="jobs")]
        self.assertIn(f"job.html?id={self.ref_job}", links)
        self.assertIn(f"batch.html?id={self.batch}", links)
        # the batch filter (from the address, as the batch page links to it)
        dom = self.browse(f"/ui/?batch={self.batch}")
        rows = [r for r in dom.find("tr", within="jobs") if dom.has_class(r, "job")]
        self.assertEqual([r["attrs"]["data-id"] for r in rows], self.batch_jobs)
        dom = self.browse("/ui/?state=failed")
        self.assertEqual([r for r in dom.find("tr", within="jobs") if dom.has_class(r, "job")],
                         [])

    def test_job_page(self):
        self.require_chromium()
        dom = self.browse(f"/ui/job.html?id={self.ref_job}", screenshot="job.png")
        self.assertEqual(dom.find("body")[0]["attrs"].get("data-ready"), "1")
        self.assertEqual(dom.find("div", class_="notice error"), [], "an error notice")
        for plot in ("plot-seconds", "plot-batches"):
            self.assertTrue(dom.find("canvas", within=plot), f"no dygraphs canvas in #{plot}")
            n = int(dom.find("div", id=plot)[0]["attrs"].get("data-points", "0"))
            self.assertGreaterEqual(n, 2, plot)
        imgs = dom.find("img")
        by_name = {}
        for img in imgs:
            by_name.setdefault(img["attrs"].get("data-artifact"), []).append(img)
        for name in ("preview.png", "reference.png", "diff.png"):
            self.assertIn(name, by_name, f"no <img> of {name}")
            for img in by_name[name]:
                self.assertEqual(img["attrs"].get("data-loaded"), "1", f"{name} did not load")
                self.assertNotIn("data-error", img["attrs"], name)
        self.assertTrue(dom.find("img", id="slider-ours") and dom.find("img", id="slider-ref"))
        self.assertTrue(dom.find("input", id="slider"))
        phases = [e["attrs"]["data-phase"] for e in dom.find("tr", within="phases")
                  if "data-phase" in e["attrs"]]
        self.assertEqual(phases[:2], ["parsing", "building"])
        self.assertIn("comparing", phases)
        verdicts = [e["attrs"]["data-verdict"] for e in dom.find("span", within="comparison")
                    if "data-verdict" in e["attrs"]]
        self.assertTrue(verdicts and verdicts[0] in ("PASS", "FAIL"), verdicts)
        report = self.d.get(f"/v1/jobs/{self.ref_job}/report").json()
        self.assertEqual(verdicts[0], report["comparison"]["verdict"])
        worst = report["comparison"]["explained"]["worst_pixels"]
        rows = [e for e in dom.find("tr", within="comparison") if dom.has_class(e, "worst")]
        self.assertEqual(len(rows), len(worst), "one row per worst pixel")

    def test_batch_page(self):
        self.require_chromium()
        dom = self.browse(f"/ui/batch.html?id={self.batch}", screenshot="batch.png")
        self.assertEqual(dom.find("body")[0]["attrs"].get("data-ready"), "1")
        rows = [e for e in dom.find("tr", within="verdicts") if dom.has_class(e, "scene")]
        self.assertEqual([r["attrs"]["data-name"] for r in rows], ["first", "second"])
        for r in rows:
            self.assertIn(r["attrs"]["data-verdict"], ("pass", "warn", "fail"))
        links = {e["attrs"]["href"] for e in dom.find("a", within="verdicts")}
        self.assertEqual(links, {f"job.html?id={j}" for j in self.batch_jobs})

    def test_live_job(self):
        """A running job, followed through its event stream: its row in the list says
        running and the list follows it; the job page's plot grows with live samples;
        a cancel shows on both without a reload by hand."""
        self.require_chromium()
        d = self.d
        jid = d.submit_id(long_spec(seconds=30))
        d.wait_state(jid, "running", timeout=30)
        c = Cdp(self.chromium, preexec_fn=daemon._die_with_parent)
        try:
            row = f"document.querySelector('tr.job[data-id=\"{jid}\"]')"
            c.navigate(self.url(f"/ui/?token={TOKEN}"))
            c.wait_for(f"{row} !== null && {row}.dataset.state === 'running'")
            c.wait_for("document.querySelector('#live').classList.contains('on')")
            c.navigate(self.url(f"/ui/job.html?id={jid}&token={TOKEN}"))
            # a running job has no convergence.json yet: the plotted points are the
            # stream's samples
            c.wait_for("document.querySelectorAll('#plot-seconds canvas').length > 0")
            c.wait_for("Number(document.querySelector('#plot-seconds').dataset.points) >= 2")
            note = c.eval("document.querySelector('#conv-note').textContent")
            self.assertTrue(note.startswith("Following the job live"), note)
            c.wait_for("document.querySelector('#phases tr[data-phase=\"optimizing\"]') !== null")
            c.screenshot(os.path.join(self.shots, "job_live.png"))
            r = d.request("DELETE", f"/v1/jobs/{jid}")
            self.assertIn(r.status, (200, 202), r)
            # the stream's terminal state event reloads the page as an ended job
            c.wait_for("document.body.dataset.ready === '1' && "
                       "document.querySelector('#job-state .badge').dataset.state === 'canceled'")
        finally:
            c.close()
        d.wait_state(jid, "canceled", timeout=30)

    def test_pages_without_the_token(self):
        self.require_chromium()
        dom = self.browse("/ui/", token=False)
        self.assertEqual([e for e in dom.find("tr") if dom.has_class(e, "job")], [])
        text = "".join(e["text"] for e in dom.find("body"))
        self.assertIn("unauthorized", text)


def main():
    missing = [what for what, ok in (("chromium", chromium_path() is not None),
                                     ("povray", shutil.which("povray") is not None)) if not ok]
    if missing and not in_ci():
        print(f"SKIP: {' and '.join(missing)} not installed (Debian packages in "
              ".ci/packages.txt); the dashboard test needs a real browser and a reference")
        sys.exit(77)
    daemon.run_tests()


if __name__ == "__main__":
    main()
