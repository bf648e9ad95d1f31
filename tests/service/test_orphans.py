"""bvhoptd: no orphaned POV-Ray (issue 10, item 3). The reference render runs in a
process group of its own with a parent-death signal, and every way a job stops stops it:

- kill -9 of the daemon during a real POV-Ray render: within 2 s no process of the
  render's group (nor any povray child of that daemon) runs; the crash leaves the pid
  file and POV-Ray's *.tmp.* scratch files, which the next start-up removes before the
  job runs again; the job then runs again (attempt 2) and succeeds, leaving no temp file;
- cancel (DELETE), drain (SIGTERM) and the job's wall limit, each during a stand-in
  POV-Ray (--povray: a script named povray that starts a child and waits): its whole
  group is gone within 2 s, the job ends canceled, requeued or failed "timeout".

The kill -9 case needs povray on PATH: without it that case is skipped and the file
exits 77 (skipped) once the others passed, except under CI=true, where it fails.

Usage: python3 test_orphans.py PATH/TO/bvhoptd SOURCE_DIR"""
import fnmatch
import os
import shutil
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, small_spec  # noqa: E402

GONE_WITHIN = 2.0  # seconds, the bound
TEMP_PATTERNS = ("*.tmp", "*.tmp.*")

# The stand-in POV-Ray: its comm is its file name, "povray"; it starts a child (in its
# group) and waits, so only a kill of the whole group ends both.
FAKE_POVRAY = "#!/bin/sh\nsleep 600 &\nwait\n"


def under_ci():
    return os.environ.get("CI") in ("true", "1")


# -- processes, from /proc --------------------------------------------------------------

def proc_stat(pid):
    """(comm, state, ppid, pgrp) of pid, or None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read().decode("utf-8", "replace")
    except OSError:
        return None
    comm = data[data.index("(") + 1:data.rindex(")")]
    fields = data[data.rindex(")") + 2:].split()
    return comm, fields[0], int(fields[1]), int(fields[2])


def running(pid):
    """A zombie does not run (init may be slow to reap what it inherited)."""
    st = proc_stat(pid)
    return st is not None and st[1] not in ("Z", "X")


def all_pids():
    return [int(n) for n in os.listdir("/proc") if n.isdigit()]


def group_members(pgid):
    """The running processes of process group pgid."""
    out = []
    for pid in all_pids():
        st = proc_stat(pid)
        if st is not None and st[3] == pgid and st[1] not in ("Z", "X"):
            out.append(pid)
    return out


def povray_children(parent):
    """Running processes named povray whose parent is `parent`."""
    out = []
    for pid in all_pids():
        st = proc_stat(pid)
        if st is not None and st[2] == parent and "povray" in st[0] and st[1] not in ("Z", "X"):
            out.append(pid)
    return out


def wait_povray(d, timeout=90):
    """The povray child of the daemon once it runs (and has exec'd into its own group)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for pid in povray_children(d.proc.pid):
            st = proc_stat(pid)
            if st is not None and st[3] == pid:
                return pid
        d.raise_if_dead("waiting for the POV-Ray child")
        time.sleep(0.01)
    raise AssertionError(f"no povray child of bvhoptd {d.proc.pid} within {timeout} s; "
                         f"stderr: {d.stderr_tail()}")


def assert_all_gone(test, pids, pgid, parent, what):
    """Within GONE_WITHIN s: none of pids runs, group pgid is empty, and no povray child
    of parent is left."""
    t0 = time.monotonic()
    while True:
        left = sorted(set([p for p in pids if running(p)] + group_members(pgid) +
                          povray_children(parent)))
        if not left:
            return time.monotonic() - t0
        if time.monotonic() - t0 > GONE_WITHIN:
            desc = {p: proc_stat(p) for p in left}
            test.fail(f"{what}: still running {GONE_WITHIN} s later: {desc}")
        time.sleep(0.01)


def temp_files(folder):
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return []
    return sorted(n for n in names if any(fnmatch.fnmatch(n, p) for p in TEMP_PATTERNS))


def read_pid_file(path):
    with open(path) as f:
        fields = f.read().split()
    return [int(x) for x in fields]


class Orphans(unittest.TestCase):
    def job_dir(self, d, jid):
        return os.path.join(d.data, "jobs", jid)

    # -- kill -9 during a real POV-Ray render ---------------------------------------------

    def test_kill9_during_reference(self):
        if shutil.which("povray") is None:
            if under_ci():
                self.fail("povray is not on PATH and CI=true (CI installs povray: "
                          ".ci/packages.txt)")
            self.skipTest("povray is not on PATH")
        d = Daemon(workers=1)
        self.addCleanup(d.close)
        d.start()
        # Big enough that POV-Ray renders for several seconds (6.6 s on the machine this was
        # written on), well past GONE_WITHIN: it must be killed, not finish by itself.
        spec = small_spec(scene="demo_gem_trio", width=3200, height=2400, reference="povray")
        jid = d.submit_id(spec)
        pov = wait_povray(d)
        daemon_pid = d.proc.pid
        folder = self.job_dir(d, jid)
        pid_file = os.path.join(folder, "povray.pid")
        deadline = time.monotonic() + 5
        while not os.path.exists(pid_file) and time.monotonic() < deadline:
            time.sleep(0.01)
        fields = read_pid_file(pid_file)
        self.assertEqual(fields[:2], [pov, pov], f"pid file {fields} for povray {pov}")
        self.assertEqual(len(fields), 3)
        members = group_members(pov)
        self.assertIn(pov, members)

        d.kill()
        took = assert_all_gone(self, members + [pov], pov, daemon_pid, "after kill -9")
        print(f"POV-Ray gone {took:.3f} s after kill -9", file=sys.stderr)
        # What the crash left for the next start-up.
        self.assertTrue(os.path.exists(pid_file))
        self.assertIn("povray.tmp.ini", temp_files(folder))

        # Start-up clears them before the job can run (no worker yet: it stays queued).
        d.set_workers(0)
        d.start()
        job = d.job(jid)
        self.assertEqual((job["state"], job["attempt"]), ("queued", 2), job)
        self.assertFalse(os.path.exists(pid_file))
        self.assertEqual(temp_files(folder), [])
        d.stop_checked()

        d.set_workers(1)
        d.start()
        job = d.wait_state(jid, "succeeded", timeout=120)
        self.assertEqual(job["attempt"], 2)
        self.assertFalse(os.path.exists(pid_file))
        self.assertEqual(temp_files(folder), [])
        # the second attempt ran in a folder of its own (svc_job_run_dir)
        run = os.path.join(folder, "attempt-2")
        self.assertFalse(os.path.exists(os.path.join(run, "povray.pid")))
        self.assertEqual(temp_files(run), [])
        self.assertTrue(os.path.exists(os.path.join(run, "reference.exr")))
        self.assertEqual(povray_children(d.proc.pid), [])
        d.stop_checked()

    # -- cancel, drain, wall limit during a stand-in POV-Ray ------------------------------

    def fake_daemon(self, workers=1):
        tmp = tempfile.mkdtemp(prefix="bvhopt-fake-povray-")
        self.addCleanup(shutil.rmtree, tmp, True)
        fake = os.path.join(tmp, "povray")
        with open(fake, "w") as f:
            f.write(FAKE_POVRAY)
        os.chmod(fake, 0o700)
        d = Daemon(workers=workers, extra_args=["--povray", fake])
        self.addCleanup(d.close)
        d.start()
        return d

    def start_hanging(self, d, **limits):
        """A job whose reference render hangs: its id, the stand-in's pid and its group's
        members (the stand-in and its child)."""
        spec = small_spec(reference="povray")
        spec["limits"].update(limits)
        jid = d.submit_id(spec)
        pov = wait_povray(d)
        members = []
        deadline = time.monotonic() + 5
        while len(members) < 2 and time.monotonic() < deadline:
            members = group_members(pov)
            time.sleep(0.01)
        self.assertEqual(len(members), 2, f"stand-in group {members}")
        return jid, pov, members

    def assert_clean(self, d, jid):
        folder = self.job_dir(d, jid)
        self.assertFalse(os.path.exists(os.path.join(folder, "povray.pid")))
        self.assertEqual(temp_files(folder), [])

    def test_cancel_kills_group(self):
        d = self.fake_daemon()
        jid, pov, members = self.start_hanging(d)
        r = d.request("DELETE", "/v1/jobs/" + jid)
        self.assertIn(r.status, (200, 202), r)
        assert_all_gone(self, members, pov, d.proc.pid, "after DELETE")
        job = d.wait_state(jid, "canceled", timeout=20)
        self.assertEqual(job["attempt"], 1)
        self.assert_clean(d, jid)
        d.stop_checked()

    def test_drain_kills_group(self):
        d = self.fake_daemon()
        jid, pov, members = self.start_hanging(d)
        daemon_pid = d.proc.pid
        t0 = time.monotonic()
        d.stop_checked()  # SIGTERM: the drain requeues the running job
        self.assertLess(time.monotonic() - t0, 10, "the drain waited for POV-Ray")
        assert_all_gone(self, members, pov, daemon_pid, "after SIGTERM")
        d.set_workers(0)
        d.start()
        self.assertEqual(d.job(jid)["state"], "queued")
        self.assert_clean(d, jid)
        d.stop_checked()

    def test_wall_limit_kills_group(self):
        d = self.fake_daemon()
        t0 = time.monotonic()
        jid, pov, members = self.start_hanging(d, wall_seconds=4)
        job = d.wait_state(jid, "failed", timeout=30)
        self.assertEqual(job.get("reason"), "timeout", job)
        self.assertLess(time.monotonic() - t0, 15)
        assert_all_gone(self, members, pov, d.proc.pid, "after the wall limit")
        self.assert_clean(d, jid)
        d.stop_checked()


def main():
    if len(sys.argv) < 3:
        sys.exit(f"usage: {sys.argv[0]} PATH/TO/bvhoptd SOURCE_DIR [unittest args]")
    daemon.EXE = os.path.abspath(sys.argv[1])
    daemon.SRC = os.path.abspath(sys.argv[2])
    argv = [sys.argv[0]] + sys.argv[3:]
    prog = unittest.main(module="__main__", argv=argv, verbosity=2, exit=False)
    res = prog.result
    if not res.wasSuccessful():
        sys.exit(1)
    if res.skipped:
        print("skipped: " + "; ".join(reason for _, reason in res.skipped), file=sys.stderr)
        sys.exit(77)
    sys.exit(0)


if __name__ == "__main__":
    main()
