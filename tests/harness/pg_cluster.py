#!/usr/bin/env python3
"""A throw-away PostgreSQL cluster for the tests labelled `postgres`.

    python3 tests/harness/pg_cluster.py start DIR   # prints the URI, also written to DIR/url
    python3 tests/harness/pg_cluster.py stop DIR    # stops the server, removes the cluster

As a module: start(dir) -> url, stop(dir), SKIP (77, the exit code CTest reads as "skipped").

The server listens on a Unix socket only (listen_addresses = ''), in a folder of its own,
so two clusters on the same fixed port never clash and nothing is reachable over TCP. Trust
authentication and fsync off: the data is thrown away after the run.

postgres refuses to run as root, so as root the server runs as the `postgres` user (through
runuser) in folders that user owns. When that user cannot reach DIR (a parent folder without
search permission), the cluster lives in a mkdtemp folder under /tmp instead; DIR still gets
the url file and a state file (cluster.json) that says where the cluster is, which stop reads.

Missing server binaries mean "skip" (exit 77) unless CI=true, where a test that cannot run is
a failure (exit 1) because CI is supposed to have installed them (.ci/packages.txt).
"""

import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile

SKIP = 77
PORT = 54329
DB_NAME = "bvhopt"
DB_USER = "postgres"
STATE_FILE = "cluster.json"
URL_FILE = "url"
# sun_path holds 108 bytes; the server appends "/.s.PGSQL.54329" (15) plus a terminator,
# so the folder must stay well below that.
MAX_SOCK_DIR = 90
TIMEOUT_S = 120


class PgUnavailable(RuntimeError):
    """The machine cannot run a PostgreSQL server (the caller skips the tests)."""


def _run(cmd, as_user=None, check=True, capture=True):
    if as_user is not None:
        cmd = ["runuser", "-u", as_user, "--"] + cmd
    # A C locale keeps initdb independent of what the caller's environment names.
    env = dict(os.environ, LC_ALL="C", LANG="C")
    for var in ("PGHOST", "PGPORT", "PGDATA", "PGUSER", "PGDATABASE", "PGPASSWORD"):
        env.pop(var, None)
    res = subprocess.run(cmd, env=env, timeout=TIMEOUT_S, check=False, text=True,
                         stdout=subprocess.PIPE if capture else None,
                         stderr=subprocess.STDOUT if capture else None)
    if check and res.returncode != 0:
        out = (res.stdout or "").strip()
        raise RuntimeError("pg_cluster: %s failed with exit code %d%s"
                           % (" ".join(cmd), res.returncode, (":\n" + out) if out else ""))
    return res


def _find_bindir():
    """The folder holding initdb, pg_ctl and postgres, or None."""
    candidates = []
    pg_config = shutil.which("pg_config")
    if pg_config:
        try:
            out = subprocess.run([pg_config, "--bindir"], stdout=subprocess.PIPE,
                                 stderr=subprocess.DEVNULL, text=True, timeout=30, check=False)
            if out.returncode == 0 and out.stdout.strip():
                candidates.append(out.stdout.strip())
        except (OSError, subprocess.SubprocessError):
            pass

    # Debian installs the server per major version; the newest first.
    def major(path):
        try:
            return int(path.split("/")[-2])
        except ValueError:
            return -1

    candidates += sorted(glob.glob("/usr/lib/postgresql/*/bin"), key=major, reverse=True)
    initdb = shutil.which("initdb")
    if initdb:
        candidates.append(os.path.dirname(os.path.realpath(initdb)))
    for d in candidates:
        if all(os.access(os.path.join(d, p), os.X_OK) for p in ("initdb", "pg_ctl", "postgres")):
            return d
    return None


def _server_user():
    """The user the server runs as: None (ourselves) unless we are root."""
    if os.geteuid() != 0:
        return None
    try:
        import pwd
        pwd.getpwnam(DB_USER)
    except KeyError:
        raise PgUnavailable("running as root and there is no '%s' user to run the server as"
                            % DB_USER)
    if shutil.which("runuser") is None:
        raise PgUnavailable("running as root and runuser (util-linux) is missing")
    return DB_USER


def _chown(path, user):
    if user is not None:
        shutil.chown(path, user=user, group=None)


def _user_can_enter(path, user):
    """True when user may search path (so every parent is traversable)."""
    if user is None:
        return True
    return _run(["test", "-x", path, "-a", "-w", path], as_user=user, check=False).returncode == 0


def _read_state(d):
    try:
        with open(os.path.join(d, STATE_FILE), encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _write_file(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _url(sock_dir):
    return "postgresql:///%s?host=%s&port=%d&user=%s" % (DB_NAME, sock_dir, PORT, DB_USER)


def start(dir):  # noqa: A002 (the documented parameter name)
    """Creates and starts a cluster for DIR; returns the URI (also in DIR/url).
    Raises PgUnavailable when the machine cannot run a server, RuntimeError on failure."""
    d = os.path.abspath(dir)
    bindir = _find_bindir()
    if bindir is None:
        raise PgUnavailable("PostgreSQL server binaries not found")
    user = _server_user()
    # A cluster left over from an interrupted run would hold the socket: stop it first.
    stop(d)
    os.makedirs(d, exist_ok=True)
    _chown(d, user)

    temps = []
    if _user_can_enter(d, user):
        root = d
    else:
        root = tempfile.mkdtemp(prefix="bvhopt-pg-", dir="/tmp")
        os.chmod(root, 0o755)
        _chown(root, user)
        temps.append(root)
    data = os.path.join(root, "data")
    sock = os.path.join(root, "sock")
    if len(sock) > MAX_SOCK_DIR:
        sock = tempfile.mkdtemp(prefix="bopg-", dir="/tmp")
        temps.append(sock)
    os.makedirs(sock, exist_ok=True)
    os.chmod(sock, 0o755)
    _chown(sock, user)
    log = os.path.join(root, "server.log")
    state = {"bindir": bindir, "data": data, "sock": sock, "log": log, "temps": temps,
             "user": user}
    # Written before initdb so that stop cleans up after a start that failed half-way.
    _write_file(os.path.join(d, STATE_FILE), json.dumps(state, indent=1) + "\n")

    _run([os.path.join(bindir, "initdb"), "-D", data, "-U", DB_USER, "--auth=trust",
          "-E", "UTF8", "--locale=C", "--no-sync"], as_user=user)
    with open(os.path.join(data, "postgresql.conf"), "a", encoding="utf-8") as f:
        f.write("\n# pg_cluster.py: a throw-away test cluster\n"
                "listen_addresses = ''\n"
                "unix_socket_directories = '%s'\n"
                "port = %d\n"
                "fsync = off\n"
                "synchronous_commit = off\n"
                "full_page_writes = off\n"
                "max_connections = 100\n" % (sock, PORT))
    open(log, "a", encoding="utf-8").close()
    _chown(log, user)
    _run([os.path.join(bindir, "pg_ctl"), "-D", data, "-l", log, "-w", "-t", "60", "start"],
         as_user=user)
    _run([os.path.join(bindir, "createdb"), "-h", sock, "-p", str(PORT), "-U", DB_USER,
          DB_NAME], as_user=user)
    url = _url(sock)
    _write_file(os.path.join(d, URL_FILE), url + "\n")
    return url


def stop(dir):  # noqa: A002
    """Stops the cluster of DIR (if any) and removes it, the url and the state file."""
    d = os.path.abspath(dir)
    state = _read_state(d)
    if state is None:
        return
    pg_ctl = os.path.join(state["bindir"], "pg_ctl")
    if os.path.isfile(os.path.join(state["data"], "postmaster.pid")):
        _run([pg_ctl, "-D", state["data"], "-m", "immediate", "-w", "stop"],
             as_user=state.get("user"), check=False)
    for p in (os.path.join(d, URL_FILE), state["data"], state["sock"], state["log"]):
        if os.path.isdir(p):
            shutil.rmtree(p, ignore_errors=True)
        elif os.path.exists(p):
            os.unlink(p)
    for t in state.get("temps", []):
        shutil.rmtree(t, ignore_errors=True)
    os.unlink(os.path.join(d, STATE_FILE))


def main(argv):
    if len(argv) != 3 or argv[1] not in ("start", "stop"):
        sys.stderr.write("usage: pg_cluster.py start|stop DIR\n")
        return 2
    try:
        if argv[1] == "start":
            print(start(argv[2]))
        else:
            stop(argv[2])
    except PgUnavailable as e:
        if os.environ.get("CI") == "true":
            sys.stderr.write("pg_cluster: %s (CI=true: failing instead of skipping)\n" % e)
            return 1
        print("SKIP: %s" % e)
        return SKIP
    except (OSError, RuntimeError, subprocess.SubprocessError) as e:
        sys.stderr.write("%s\n" % e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
