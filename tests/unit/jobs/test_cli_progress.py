#!/usr/bin/env python3
"""bvhopt's progress line, Ctrl-C and per-command help, as a user meets them.

  interrupt  `bvhopt optimize` with stderr on a pseudo-terminal (pty) and no BVHOPT_PROGRESS:
             progress lines are drawn in place (\\r, clear to the end of the line) with the
             cost, its reduction and the elapsed time; SIGINT after the first one stops the
             run: exit 130, the --json report (stdout, a pipe) has stop_reason "interrupted"
             and an SAH cost not above the start, and the line is cleared before the end. The
             text report says "stopped:    interrupted". With -o the best tree so far is
             still written: `optimize --start` on it starts at the reported sah_cost_after.
             `render` interrupted while it optimizes exits 130 and leaves no image.
  kill       a second SIGINT while the first one waits for a long optimizer batch to end
             kills the process at once (SIGINT's default: killed by the signal, not 130).
  batch      `bvhopt batch` interrupted during its first scene: exit 130, one line saying
             which scene it stopped at and that nothing was written, and no --json,
             --markdown or summary file.
  quiet      the same commands with stderr a pipe (not a terminal): nothing on stderr, and
             stdout exactly one JSON object / the usual report; BVHOPT_PROGRESS=0 on a pty
             draws nothing either, and BVHOPT_PROGRESS=1 on a pipe draws the line.
  help       `bvhopt COMMAND --help` and `bvhopt help COMMAND` for every command: exit 0, the
             same text on stdout, nothing on stderr, and every option the command's parser
             knows (string literals read from its jobs/cli/*.c source, plus a table kept
             here) is named; build's help names none of render's options; the overview
             points to the per-command help; an unknown `help X` is a usage error (2).
"""

import argparse
import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import tempfile
import time

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL: " + what, file=sys.stderr)
    return cond


def env_without_progress(**extra):
    env = dict(os.environ)
    env.pop("BVHOPT_PROGRESS", None)
    env.update(extra)
    return env


def run_on_pty(argv, env, interrupt_on=None, timeout=60.0, again_after=None):
    """Runs argv with stderr on a new pty (stdout a pipe). When interrupt_on (a regex) first
    matches the pty's text, sends SIGINT, and when again_after is a number of seconds, a
    second SIGINT that long after the first. Returns (exit status, stdout, pty text,
    interrupted at all)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=slave, env=env)
    os.close(slave)
    out, tty = b"", b""
    sent = False
    sent_at, again_sent = None, False
    deadline = time.monotonic() + timeout
    fds = [master, proc.stdout.fileno()]
    while fds and time.monotonic() < deadline:
        ready, _, _ = select.select(fds, [], [], 0.2)
        for fd in ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # EIO: the pty's last writer has gone
                chunk = b""
            if not chunk:
                fds.remove(fd)
            elif fd == master:
                tty += chunk
            else:
                out += chunk
        if (interrupt_on is not None and not sent and
                re.search(interrupt_on, tty.decode("utf-8", "replace"))):
            proc.send_signal(signal.SIGINT)
            sent = True
            sent_at = time.monotonic()
        if (again_after is not None and sent and not again_sent and proc.poll() is None and
                time.monotonic() - sent_at >= again_after):
            proc.send_signal(signal.SIGINT)
            again_sent = True
        if proc.poll() is not None and not ready:
            break
    try:
        rc = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        proc.kill()
        rc = proc.wait()
        check(False, "%s did not end within %.0f s" % (" ".join(argv[1:3]), timeout))
    os.close(master)
    proc.stdout.close()
    return rc, out.decode("utf-8", "replace"), tty.decode("utf-8", "replace"), sent


def progress_lines(tty):
    """The lines drawn in place: what follows each "\\r\\x1b[K"."""
    return [p for p in tty.split("\r\x1b[K") if p]


def make_scene(bvhopt, tmp):
    scene = os.path.join(tmp, "hairball.pov")
    r = subprocess.run([bvhopt, "generate", "hairball", "-o", scene, "--size", "20000"],
                       capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        print(r.stderr, file=sys.stderr)
        sys.exit(1)
    return scene


# A run that would go on for a minute: only SIGINT ends it quickly.
LONG = ["--time-limit", "60", "--converge", "0"]
FIRST_BATCH = r"optimize: batch \d+, cost [0-9.e+]+ \([-+][0-9.]+%\), [0-9.]+ s elapsed, "


def test_interrupt(bvhopt, tmp):
    scene = make_scene(bvhopt, tmp)
    t0 = time.monotonic()
    best = os.path.join(tmp, "best.bvh")
    rc, out, tty, sent = run_on_pty([bvhopt, "optimize", scene, "--json", "-o", best] + LONG,
                                    env_without_progress(), interrupt_on=FIRST_BATCH)
    took = time.monotonic() - t0
    check(sent, "no progress line on the terminal before the run ended: %r" % tty[-300:])
    check(rc == 130, "optimize after SIGINT: exit %d, expected 130" % rc)
    check(took < 30, "optimize took %.1f s after SIGINT (a 60 s limit): not stopped" % took)
    lines = progress_lines(tty)
    check(any(re.match(FIRST_BATCH + r"([0-9.]+ s|[0-9:]+) left", l) for l in lines),
          "no line with batch, cost, reduction, elapsed and time left: %r" % lines[:3])
    check(tty.endswith("\r\x1b[K"), "the progress line was not cleared at the end: %r"
          % tty[-120:])
    check("\n" not in tty, "the progress output has a newline (not redrawn in place): %r"
          % tty[-200:])
    try:
        report = json.loads(out)
    except ValueError:
        report = {}
        check(False, "stdout is not one JSON object: %r" % out[:200])
    if report:
        check(report.get("stop_reason") == "interrupted",
              "stop_reason %r, expected interrupted" % report.get("stop_reason"))
        before, after = report.get("sah_cost_before"), report.get("sah_cost_after")
        check(isinstance(before, float) and isinstance(after, float) and after <= before,
              "SAH cost after %r above the start %r" % (after, before))
        check(report.get("batches", 0) >= 1, "no batch ran: %r" % report.get("batches"))
        # -o still wrote the best tree so far: the one the report's cost after is of.
        check(os.path.exists(best), "optimize -o wrote no tree after SIGINT")
        if os.path.exists(best) and isinstance(after, float):
            r = subprocess.run([bvhopt, "optimize", scene, "--start", best, "--max-batches", "1",
                                "--json"], capture_output=True, text=True, timeout=60,
                               env=env_without_progress())
            again = json.loads(r.stdout) if r.returncode == 0 else {}
            start = again.get("sah_cost_before")
            check(isinstance(start, float) and abs(start - after) <= 1e-9 * after,
                  "the tree -o wrote starts at %r, the report's sah_cost_after is %r (exit %d)"
                  % (start, after, r.returncode))
    # The text report says it too.
    rc, out, tty, sent = run_on_pty([bvhopt, "optimize", scene] + LONG,
                                    env_without_progress(), interrupt_on=FIRST_BATCH)
    check(sent and rc == 130, "text optimize after SIGINT: exit %d (sent %s)" % (rc, sent))
    check("stopped:    interrupted after " in out, "text report without 'stopped:    "
          "interrupted': %r" % out[-400:])
    check(out.startswith("scene:      "), "text report does not start as usual: %r" % out[:80])
    # render, interrupted while optimizing: exit 130, one error line, no image.
    image = os.path.join(tmp, "interrupted.exr")
    rc, out, tty, sent = run_on_pty(
        [bvhopt, "render", scene, "-o", image, "--width", "64", "--height", "48"] + LONG,
        env_without_progress(), interrupt_on=r"render \(optimizing\): batch \d+")
    check(sent and rc == 130, "render after SIGINT: exit %d (sent %s)" % (rc, sent))
    check("bvhopt: render: interrupted" in tty, "render: no 'interrupted' message: %r"
          % tty[-200:])
    check(not os.path.exists(image) and not os.path.exists(image[:-4] + ".png"),
          "render wrote an image after SIGINT")
    check(out == "", "render printed a report after SIGINT: %r" % out[:200])


def test_kill(bvhopt, tmp):
    # Batches of every inner node of 40000 triangles take about a second each (0.3 s at
    # 20000 on the 2-core CI machine), far longer than the 0.3 s between the signals.
    scene = os.path.join(tmp, "big.pov")
    r = subprocess.run([bvhopt, "generate", "hairball", "-o", scene, "--size", "40000"],
                       capture_output=True, text=True, timeout=60)
    check(r.returncode == 0, "generate: %s" % r.stderr)
    t0 = time.monotonic()
    rc, out, tty, sent = run_on_pty([bvhopt, "optimize", scene, "--batch", "1", "--json"] + LONG,
                                    env_without_progress(), interrupt_on=r"optimize: batch \d+",
                                    again_after=0.3)
    took = time.monotonic() - t0
    check(sent, "no progress line before the run ended: %r" % tty[-300:])
    check(rc == -signal.SIGINT, "second SIGINT: exit %r, expected killed by SIGINT (%d)"
          % (rc, -signal.SIGINT))
    check(took < 30, "the second SIGINT took %.1f s to end the run" % took)
    check(out == "", "a report after the second SIGINT: %r" % out[:200])


def test_batch(bvhopt, tmp):
    scenes = os.path.join(tmp, "scenes")
    os.mkdir(scenes)
    for name in ("a.pov", "b.pov"):
        r = subprocess.run([bvhopt, "generate", "hairball", "-o", os.path.join(scenes, name),
                            "--size", "20000"], capture_output=True, text=True, timeout=60)
        check(r.returncode == 0, "generate: %s" % r.stderr)
    out_dir = os.path.join(tmp, "out")
    summary, markdown = os.path.join(tmp, "summary.json"), os.path.join(tmp, "summary.md")
    t0 = time.monotonic()
    rc, out, tty, sent = run_on_pty(
        [bvhopt, "batch", scenes, "--out", out_dir, "--json", summary, "--markdown", markdown,
         "--width", "320", "--height", "240", "--time-limit", "60"],
        env_without_progress(), interrupt_on=r"batch: 1/2 a\.pov: ")
    took = time.monotonic() - t0
    check(sent, "no batch progress line before the run ended: %r" % tty[-300:])
    check(rc == 130, "batch after SIGINT: exit %d, expected 130" % rc)
    check(took < 30, "batch took %.1f s after SIGINT (a 60 s limit per scene)" % took)
    # During scene 1, or (if it was that quick) after it and before scene 2: never scene 2.
    m = re.search(r"bvhopt: batch: (interrupted [^\r\n]*)", tty)
    check(m is not None, "batch: no 'interrupted' line: %r" % tty[-300:])
    if m:
        msg = m.group(1)
        check(msg.startswith("interrupted during scene 1 of 2 (a.pov), 0 finished") or
              msg.startswith("interrupted after scene 1 of 2 (a.pov) finished, before scene 2"),
              "batch: the message names the wrong scene: %r" % msg)
        check("no summary or report written" in msg, "batch: %r" % msg)
    check(not os.path.exists(summary) and not os.path.exists(markdown),
          "batch wrote its summary after SIGINT")
    check(out == "", "batch printed a report after SIGINT: %r" % out[:200])


def test_quiet(bvhopt, tmp):
    scene = make_scene(bvhopt, tmp)
    short = ["--max-batches", "3"]
    r = subprocess.run([bvhopt, "optimize", scene, "--json"] + short, capture_output=True,
                       text=True, timeout=60, env=env_without_progress())
    check(r.returncode == 0, "optimize --json: exit %d" % r.returncode)
    check(r.stderr == "", "stderr not a terminal, yet: %r" % r.stderr[:200])
    try:
        report = json.loads(r.stdout)
        check(report.get("stop_reason") == "batch_limit", "stop_reason %r, expected "
              "batch_limit" % report.get("stop_reason"))
    except ValueError:
        check(False, "stdout is not one JSON object: %r" % r.stdout[:200])
    r = subprocess.run([bvhopt, "optimize", scene] + short, capture_output=True, text=True,
                       timeout=60, env=env_without_progress())
    check(r.returncode == 0 and r.stderr == "", "text optimize: exit %d, stderr %r"
          % (r.returncode, r.stderr[:200]))
    check(r.stdout.startswith("scene:      ") and "\x1b" not in r.stdout,
          "text report not as before: %r" % r.stdout[:200])
    image = os.path.join(tmp, "quiet.exr")
    r = subprocess.run([bvhopt, "render", scene, "-o", image, "--width", "32", "--height", "24"],
                       capture_output=True, text=True, timeout=60, env=env_without_progress())
    check(r.returncode == 0 and r.stderr == "", "render: exit %d, stderr %r"
          % (r.returncode, r.stderr[:200]))
    # BVHOPT_PROGRESS=0 silences a terminal; =1 draws on a pipe.
    rc, out, tty, _ = run_on_pty([bvhopt, "optimize", scene, "--json"] + short,
                                 env_without_progress(BVHOPT_PROGRESS="0"))
    check(rc == 0 and tty == "", "BVHOPT_PROGRESS=0 on a terminal: exit %d, %r" % (rc, tty[:200]))
    r = subprocess.run([bvhopt, "optimize", scene, "--json"] + short, capture_output=True,
                       timeout=60, env=env_without_progress(BVHOPT_PROGRESS="1"))
    err = r.stderr.decode("utf-8", "replace")  # bytes: text mode would turn \r into \n
    check(r.returncode == 0 and "\r\x1b[Koptimize: " in err,
          "BVHOPT_PROGRESS=1 on a pipe drew nothing: %r" % err[:200])
    check(err.endswith("\r\x1b[K"), "forced line not cleared: %r" % err[-80:])


# Options every command takes, kept here as well, so that the test fails even if the source
# scan below found nothing; render's --bvh and build/optimize's -o and --start are the tree
# file options.
LIB = ["-L", "--confine"]
TREE = ["--builder", "--bins", "--collapse", "--max-leaf", "--ct", "--ci"]
OPT = ["--select", "--batch", "--time-limit", "--max-batches", "--target-cost", "--converge",
       "--random-after", "--seed", "--trace"]
TABLE = {
    "check": ["--json"] + LIB,
    "build": TREE + ["--repeat", "--threads", "--json", "-o"] + LIB,
    "optimize": TREE + OPT + ["--parallel", "--threads", "--json", "-o", "--start"] + LIB,
    "main": ["--scene", "--out", "--reference"] + LIB,
    "convert": ["-o", "--normals", "--width", "--height"] + LIB,
    "generate": ["-o", "--seed", "--size"],
    "render": TREE + OPT + ["-o", "--width", "--height", "--threads", "--intersect", "--bvh",
                            "--reference", "--report", "--inspect", "--objective",
                            "--sample-stride", "--render-repeat"] + LIB,
    "batch": ["--baseline", "--write-baseline", "--out", "--json", "--markdown", "--junit",
              "--threshold-cost-fail", "--threshold-cost-warn", "--threshold-mean-error",
              "--threshold-comparison", "--threshold-render-warn", "--threshold-render-min",
              "--width", "--height", "--builder", "--time-limit", "--slurm", "--sbatch",
              "--slurm-partition", "--slurm-time"] + LIB,
}
# Literals in the parsers that are no option of the command: help itself, the hidden Slurm
# task option, and sbatch's own arguments that cli_batch_slurm.c passes on.
NOT_OPTIONS = {"--help", "-h", "--slurm-task", "--parsable", "--partition", "--wait"}
# Options only render takes: build's help must name none of them.
RENDER_ONLY = ["--width", "--height", "--bvh", "--reference", "--intersect", "--report",
               "--inspect", "--objective", "--time-limit", "--select"]


def literals(text):
    return set(re.findall(r'"(--?[A-Za-z][A-Za-z0-9-]*)"', text)) - NOT_OPTIONS


def function_body(text, signature):
    m = re.search(re.escape(signature) + r".*?\n}\n", text, re.S)
    return m.group(0) if m else ""


def parser_options(src):
    """Each command's options, read from the string literals of its parser's source."""
    def read(name):
        with open(os.path.join(src, "jobs", "cli", name)) as f:
            return f.read()
    build_src = read("cli_build.c")
    shared_tree = literals(function_body(build_src, "int job__cli_build_option("))
    optimize_src = read("cli_optimize.c")
    optimizer = literals(function_body(optimize_src, "static int parse_optimizer_option("))
    found = {
        "check": literals(read("cli_check.c")),
        "build": literals(build_src),
        "optimize": literals(optimize_src) | shared_tree,
        "main": literals(read("cli_main.c")),
        "convert": literals(read("cli_convert.c")),
        "generate": literals(read("cli_generate.c")),
        "render": literals(read("cli_render.c")) | shared_tree | optimizer,
        "batch": literals(read("cli_batch.c")) | literals(read("cli_batch_slurm.c")),
    }
    check(len(shared_tree) >= 6 and len(optimizer) >= 9,
          "the source scan found too few shared options: %s, %s" % (shared_tree, optimizer))
    return found


def mentions(text, option):
    return re.search(r"(?<![A-Za-z0-9-])" + re.escape(option) + r"(?![A-Za-z0-9-])", text)


def test_help(bvhopt, src):
    found = parser_options(src)
    for cmd, table in TABLE.items():
        a = subprocess.run([bvhopt, cmd, "--help"], capture_output=True, text=True, timeout=30)
        b = subprocess.run([bvhopt, "help", cmd], capture_output=True, text=True, timeout=30)
        c = subprocess.run([bvhopt, cmd, "-h"], capture_output=True, text=True, timeout=30)
        check(a.returncode == 0 and b.returncode == 0 and c.returncode == 0,
              "%s help: exit %d / %d / %d" % (cmd, a.returncode, b.returncode, c.returncode))
        check(a.stderr == "" and b.stderr == "", "%s help wrote to stderr: %r" % (cmd, a.stderr))
        check(a.stdout == b.stdout == c.stdout,
              "%s --help, -h and help %s differ" % (cmd, cmd))
        check(a.stdout.startswith("usage: bvhopt %s" % cmd), "%s --help starts %r"
              % (cmd, a.stdout[:60]))
        check(a.stdout.count("\n") >= 8, "%s --help is only %d lines"
              % (cmd, a.stdout.count("\n")))
        for option in sorted(set(table) | found[cmd]):
            check(mentions(a.stdout, option), "%s --help does not mention %s" % (cmd, option))
    build = subprocess.run([bvhopt, "build", "--help"], capture_output=True, text=True).stdout
    for option in RENDER_ONLY:
        check(not mentions(build, option), "build --help mentions render's %s" % option)
    overview = subprocess.run([bvhopt, "--help"], capture_output=True, text=True)
    check(overview.returncode == 0 and "bvhopt COMMAND --help" in overview.stdout,
          "the overview does not point to the per-command help")
    for cmd in TABLE:
        check(("  bvhopt %s " % cmd) in overview.stdout, "the overview lacks %s" % cmd)
    bad = subprocess.run([bvhopt, "help", "frobnicate"], capture_output=True, text=True)
    check(bad.returncode == 2 and "unknown command 'frobnicate'" in bad.stderr,
          "help frobnicate: exit %d, %r" % (bad.returncode, bad.stderr))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bvhopt", required=True)
    ap.add_argument("--source", required=True, help="the source tree (for the parsers)")
    ap.add_argument("what", choices=["interrupt", "kill", "batch", "quiet", "help"])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bvhopt-progress-") as tmp:
        if args.what == "interrupt":
            test_interrupt(args.bvhopt, tmp)
        elif args.what == "kill":
            test_kill(args.bvhopt, tmp)
        elif args.what == "batch":
            test_batch(args.bvhopt, tmp)
        elif args.what == "quiet":
            test_quiet(args.bvhopt, tmp)
        else:
            test_help(args.bvhopt, args.source)
    if failures:
        print("%d checks failed" % len(failures), file=sys.stderr)
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
