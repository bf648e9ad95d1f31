#!/usr/bin/env python3
"""Scenes sent to bvhoptd are confined to their own folder, and a broken scene is refused
when it is submitted, not when a worker gets to it.

Every #include leading out of the scene's folder (an absolute path, a '..' escape into
another upload or the data folder, a symlink out) is a 422 scene error at the include's
file:line:column, through the one-shot POST and through an uploaded tar, and the answer
holds no byte of the file it named. No server path appears in any answer."""
import os
import secrets
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, is_problem, job_id_of, small_spec  # noqa: E402
from test_bad_input import tar_bytes  # noqa: E402

HEAD = (b"#version 3.7;\n"
        b"camera { location <0, 1, -5> look_at <0, 0, 0> }\n")
INCLUDE_LINE = 3  # the #include comes right after HEAD
TRI = (b"mesh2 {\n  vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n"
       b"  face_indices { 1, <0,1,2> }\n  pigment { color rgb <1, 0, 0> }\n}\n")


def including(target, indent=b""):
    """A scene whose line 3 includes target (column 10 + len(indent))."""
    return HEAD + indent + b'#include "' + target.encode() + b'"\n' + TRI


class SceneSafety(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="bvhopt-scene-safety-")
        # A secret only the daemon's user can read, written so that a parser reading it
        # would quote it in its error ("found undeclared identifier 'Secret_...'").
        cls.token = "Secret_" + secrets.token_hex(8)
        cls.secret = os.path.join(cls.tmp, "secret.inc")
        with open(cls.secret, "w") as f:
            f.write(cls.token + " {\n")
        # Server-side scenes: one reaches the secret through a symlink, one through '..'.
        cls.scenes = os.path.join(cls.tmp, "scenes")
        os.makedirs(cls.scenes)
        os.symlink(cls.tmp, os.path.join(cls.scenes, "lib"))
        with open(os.path.join(cls.scenes, "linked.pov"), "wb") as f:
            f.write(including("lib/secret.inc"))
        with open(os.path.join(cls.scenes, "climbs.pov"), "wb") as f:
            f.write(including("../secret.inc"))
        with open(os.path.join(cls.scenes, "fine.pov"), "wb") as f:
            f.write(including("part.inc"))
        with open(os.path.join(cls.scenes, "part.inc"), "wb") as f:
            f.write(b"// a part\n")
        cls.d = Daemon(workers=0, scenes=False, extra_args=["--scenes", cls.scenes]).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def assertSceneError(self, r, line, column, what, sent=b""):
        """A 422 invalid-scene problem with one error at scene.pov-relative line:column,
        naming no server path and quoting nothing of the secret (sent: the scene text,
        which the message may quote back)."""
        self.assertEqual(r.status, 422, f"{what}: {r!r}")
        self.assertTrue(is_problem(r), f"{what}: {r!r}")
        p = r.json()
        self.assertTrue(p["type"].endswith(":invalid-scene"), f"{what}: {p}")
        self.assertEqual(len(p["errors"]), 1, f"{what}: {p}")
        e = p["errors"][0]
        self.assertEqual((e["line"], e["column"]), (line, column), f"{what}: {e}")
        self.assertFalse(os.path.isabs(e["file"]), f"{what}: {e}")
        text = r.body.decode("utf-8", "replace")
        for leak in (self.token, "Secret_", "root:", "PATH=", self.d.data, self.tmp):
            if leak.encode() in sent:
                continue
            self.assertNotIn(leak, text, f"{what}: the answer quotes {leak!r}")
        return e

    def one_shot(self, body):
        return self.d.request("POST", "/v1/jobs?width=32&height=24", body=body,
                              headers={"Content-Type": "text/x-povray"})

    def upload_tar(self, entries):
        r = self.d.request("POST", "/v1/scenes", body=tar_bytes(entries),
                           headers={"Content-Type": "application/x-tar"})
        self.assertEqual(r.status, 201, f"uploading is not parsing: {r!r}")
        return r.json()["scene_id"]

    def count_jobs(self):
        return len(self.d.list_all()[0])

    def test_absolute_paths(self):
        before = self.count_jobs()
        for target in (self.secret, "/etc/passwd", "/proc/self/environ"):
            for indent in (b"", b"   "):
                body = including(target, indent)
                e = self.assertSceneError(self.one_shot(body), INCLUDE_LINE, 10 + len(indent),
                                          f"one-shot {target}", body)
                self.assertEqual(e["file"], "scene.pov")
                self.assertIn("absolute", e["message"])
            sid = self.upload_tar([("main.pov", "file", including(target))])
            e = self.assertSceneError(self.d.submit(small_spec(scene=sid), expect=None),
                                      INCLUDE_LINE, 10, f"tar {target}", including(target))
            self.assertEqual(e["file"], "main.pov")
        self.assertEqual(self.count_jobs(), before, "a refused scene made a job")

    def test_dot_dot_escapes(self):
        # another upload's file, readable by the daemon
        other = self.upload_tar([("main.pov", "file", HEAD + TRI), ("parts", "dir", None),
                                 ("parts/secret.inc", "file", (self.token + " {\n").encode())])
        targets = [f"../{other}/parts/secret.inc", "../../tokens", "parts/../../x.inc",
                   "../" * 12 + self.secret.lstrip("/")]
        for target in targets:
            e = self.assertSceneError(self.one_shot(including(target)), INCLUDE_LINE, 10,
                                      f"one-shot {target}", including(target))
            self.assertIn("..", e["message"])
            sid = self.upload_tar([("main.pov", "file", including(target)),
                                   ("parts", "dir", None), ("parts/x.inc", "file", b"\n")])
            self.assertSceneError(self.d.submit(small_spec(scene=sid), expect=None),
                                  INCLUDE_LINE, 10, f"tar {target}", including(target))
        # an include from a nested file is placed in that file
        sid = self.upload_tar([("main.pov", "file", HEAD + b'#include "parts/a.inc"\n'),
                               ("parts", "dir", None),
                               ("parts/a.inc", "file", b'\n  #include "../../up.inc"\n')])
        e = self.assertSceneError(self.d.submit(small_spec(scene=sid), expect=None), 2, 12,
                                  "nested include")
        self.assertEqual(e["file"], "parts/a.inc")

    def test_server_side_scenes(self):
        for name in ("linked", "climbs"):
            e = self.assertSceneError(self.d.submit(small_spec(scene=name), expect=None),
                                      INCLUDE_LINE, 10, name)
            self.assertEqual(e["file"], f"{name}.pov")
        self.d.submit_id(small_spec(scene="fine"))  # an include inside the folder is fine

    def test_refused_tars_name_no_server_path(self):
        for entries in ([("a", "file", b"x"), ("a/b.pov", "file", HEAD)],
                        [("a", "dir", None), ("a/x", "file", b"x"), ("a", "file", b"y")],
                        [("../up.pov", "file", HEAD)], [("/abs.pov", "file", HEAD)],
                        [("main.pov", "file", HEAD), ("l", "symlink", "/etc")]):
            r = self.d.request("POST", "/v1/scenes", body=tar_bytes(entries),
                               headers={"Content-Type": "application/x-tar"})
            self.assertIn(r.status, (400, 413, 422), f"{entries}: {r!r}")
            text = r.body.decode("utf-8", "replace")
            for leak in (self.d.data, os.path.realpath(self.d.data), ".tmp-", "/tmp/"):
                self.assertNotIn(leak, text, f"{entries}: the answer names a server path")

    def test_missing_include(self):
        r = self.one_shot(including("nowhere.inc"))
        e = self.assertSceneError(r, INCLUDE_LINE, 10, "missing include")
        self.assertIn("nowhere.inc", e["message"])


class MissingAtRunTime(unittest.TestCase):
    """An include that is gone by the time a worker parses the scene fails the job as a
    scene error (reason parse_error), never as internal."""

    def test_parse_error_reason(self):
        tmp = tempfile.mkdtemp(prefix="bvhopt-scene-safety-")
        try:
            with open(os.path.join(tmp, "part.inc"), "wb") as f:
                f.write(TRI)
            with open(os.path.join(tmp, "vanishing.pov"), "wb") as f:
                f.write(including("part.inc"))
            with Daemon(workers=0, scenes=False, extra_args=["--scenes", tmp]) as d:
                jid = d.submit_id(small_spec(scene="vanishing"))
                d.stop_checked()
                os.remove(os.path.join(tmp, "part.inc"))
                d.set_workers(1)
                d.start()
                job = d.wait_state(jid, daemon.TERMINAL, timeout=60)
                self.assertEqual((job["state"], job["reason"]), ("failed", "parse_error"), job)
                self.assertEqual(job["attempt"], 1, "a scene error is never retried")
                errors = job["error"]["errors"]
                self.assertEqual([(x["file"], x["line"], x["column"]) for x in errors],
                                 [("vanishing.pov", INCLUDE_LINE, 10)], errors)
                self.assertNotIn(tmp, str(job))
                r = d.get(f"/v1/jobs/{jid}/report")
                self.assertNotIn(tmp, r.body.decode("utf-8", "replace"))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    daemon.run_tests()
