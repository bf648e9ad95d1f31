"""The optimizer's convergence plots (bench/optimizer.py) start their log time axis at the
first batch: no point is drawn before it, and the start tree (batch 0, t = 0) is a level,
not a line from an invented time. gnuplot's `set table` lists what a plot would draw."""
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "bench"))
import optimizer  # noqa: E402


def drawn_points(script, table):
    """The (x, y) points gnuplot draws for script, through `set table`."""
    body = [c for c in script if not c.startswith(("set terminal", "set output"))]
    subprocess.run(["gnuplot"], input="\n".join([f"set table '{table}'"] + body) + "\n",
                   text=True, check=True)
    points = []
    with open(table) as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 2 and parts[-1] in ("i", "o") and not line.startswith("#"):
                points.append((float(parts[0]), float(parts[1])))
    return points


def main():
    if shutil.which("gnuplot") is None:
        print("SKIP: gnuplot not installed")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        a = os.path.join(tmp, "sweep.csv")
        b = os.path.join(tmp, "median.csv")
        with open(a, "w") as f:
            f.write("0,0.0,100\n1,0.013,90\n2,0.02,85\n10,0.5,80\n")
        with open(b, "w") as f:
            f.write("0,0.0,120\n1,0.004,100\n5,0.3,82\n")
        traces = [("sweep", a), ("median", b)]
        script = optimizer.plot_script("t", traces, "seconds", os.path.join(tmp, "t.png"))
        assert "set logscale x" in script, script
        pts = drawn_points(script, os.path.join(tmp, "table.txt"))
        xs = [x for x, _ in pts]
        assert xs, "nothing drawn"
        # The first batch of either run ended at 0.004 s: nothing is drawn before it.
        assert min(xs) >= 0.004 * (1 - 1e-9), min(xs)
        # The start trees appear as their levels, each across the drawn range.
        for level in (100.0, 120.0):
            on_level = [x for x, y in pts if abs(y - level) < 1e-9]
            assert on_level and min(on_level) <= 0.0041, (level, on_level[:3])
        # Over batches the axis is linear and batch 0 is a point of each line.
        script = optimizer.plot_script("t", traces, "batch", os.path.join(tmp, "t.png"))
        assert "set logscale x" not in script
        pts = drawn_points(script, os.path.join(tmp, "table2.txt"))
        assert (0.0, 100.0) in pts and (0.0, 120.0) in pts, pts
    print("ok: the time axis starts at the first batch")
    return 0


if __name__ == "__main__":
    sys.exit(main())
