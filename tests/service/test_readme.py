"""The README's curl examples run against a real bvhoptd.

The examples are the fenced ```sh blocks between `<!-- curl-examples -->` and
`<!-- /curl-examples -->` in README.md. They are run in order as one sh script (so an
example may use a variable an earlier one set), from the source folder, with `set -e`
and curl made to fail on HTTP errors (--fail-with-body); the address in them
(127.0.0.1:8080 or localhost:8080) is replaced by the test daemon's, and $BVHOPTD and
$PORT are set. Each curl command must exit 0. Exit 77 (skipped) while the README has no
such section.

Usage: python3 test_readme.py PATH/TO/bvhoptd SOURCE_DIR"""
import os
import re
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon  # noqa: E402

BEGIN, END = "<!-- curl-examples -->", "<!-- /curl-examples -->"


def examples(readme):
    if BEGIN not in readme or END not in readme:
        return None
    section = readme.split(BEGIN, 1)[1].split(END, 1)[0]
    blocks = re.findall(r"^```(?:sh|shell|bash)[^\n]*\n(.*?)^```", section, re.M | re.S)
    return "\n".join(blocks)


class Readme(unittest.TestCase):
    def test_curl_examples(self):
        with open(os.path.join(daemon.SRC, "README.md")) as f:
            script = examples(f.read())
        self.assertTrue(script and "curl" in script, "curl-examples section without curl")
        with Daemon(workers=1) as d:
            addr = f"127.0.0.1:{d.port}"
            body = re.sub(r"(127\.0\.0\.1|localhost):8080", addr, script)
            # every curl command line, numbered, so a failure names the example
            n_curl = len(re.findall(r"(^|[;&|(`$]\s*)curl\s", body, re.M))
            self.assertGreater(n_curl, 0)
            prologue = ("set -eu\n"
                        "curl() { command curl --silent --show-error --fail-with-body "
                        "--max-time 60 \"$@\"; }\n")
            env = dict(os.environ, BVHOPTD=f"http://{addr}", PORT=str(d.port))
            p = subprocess.run(["sh", "-x", "-c", prologue + body], cwd=daemon.SRC, env=env,
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(p.returncode, 0,
                             f"README examples failed (exit {p.returncode}):\n"
                             f"stdout:\n{p.stdout[-3000:]}\nstderr:\n{p.stderr[-3000:]}")


if __name__ == "__main__":
    if len(sys.argv) >= 3:
        with open(os.path.join(sys.argv[2], "README.md")) as f:
            if examples(f.read()) is None:
                print(f"skipped: README.md has no {BEGIN} ... {END} section yet")
                sys.exit(77)
    daemon.run_tests()
