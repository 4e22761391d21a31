"""Benchmark of the Python bindings (docs/python.md, "Cost"): not a test; prints medians.

    python crates/wmr-py/benches/python_overhead.py [--wmr target/release/wmr] [--repeats 7]

1. The cost of a control tick with a controller written in Python against the built-in ones, on
   the `line` scenario (20 s at 1 kHz: 20 000 ticks, each with the plant's RK4 steps): a Python
   controller that returns a constant torque (the call machinery alone: GIL, the Measurement
   object, the call, reading the command back) and one that computes Kanayama's law (a few
   lines of Python arithmetic), each run alone; per tick = wall time / ticks.
2. `wmr.run(name)` (every column as numpy arrays) against the CLI's `wmr run NAME --out DIR
   --quiet` (a process that writes the CSVs), on `line` and `study_eight`.

Every variant is timed `repeats` times, interleaved, on the same core set; the median is printed.
"""

import argparse
import math
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import wmr


class Constant:
    """Constant zero torque: the cost of the Python call alone."""

    def __init__(self, params, context):
        self.command = wmr.torque(0.0, 0.0)

    def step(self, t, m):
        return self.command


class Kanayama:
    """v = v_r cos e_θ + k_x e_x, ω = ω_r + v_r (k_y e_y + k_θ sin e_θ)."""

    def __init__(self, params, context):
        self.kx, self.ky, self.ktheta = 1.0, 4.0, 2.0

    def step(self, t, m):
        return wmr.velocity(
            m.v_r * math.cos(m.e_theta) + self.kx * m.e_x,
            m.omega_r + m.v_r * (self.ky * m.e_y + self.ktheta * math.sin(m.e_theta)),
        )


def timed(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--wmr", default=str(Path(__file__).resolve().parents[3] / "target" / "release" / "wmr"))
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    wmr.register_controller("bench_constant", Constant)
    wmr.register_controller("bench_kanayama", Kanayama)
    base = wmr.scenario("line")
    for kind in ["bench_constant", "bench_kanayama"]:
        base.add_controller(kind, name=kind)
    ticks = round(base["simulation.duration"] / base["simulation.control_period"])
    variants = {}
    for name, _ in base.controllers:
        s = base.copy()
        s.keep_controllers([name])
        variants[name] = s
    per_tick = {n: [] for n in variants}
    for _ in range(a.repeats):
        for n, s in variants.items():
            per_tick[n].append(timed(lambda: wmr.run(s)) / ticks)
    print(f"1. per control tick on `line` ({ticks} ticks, median of {a.repeats}):")
    for n, v in per_tick.items():
        print(f"   {n:<20} {statistics.median(v) * 1e6:8.2f} µs")
    py = statistics.median(per_tick["bench_constant"])
    rust = min(statistics.median(per_tick[k]) for k in ["kinematic_pd", "computed_torque"])
    print(f"   Python call overhead (constant − fastest built-in): {(py - rust) * 1e6:.2f} µs per tick")

    print(f"\n2. wmr.run against `wmr run … --quiet` (median of {a.repeats}):")
    for name in ["line", "study_eight"]:
        py_t, cli_t = [], []
        for _ in range(a.repeats):
            py_t.append(timed(lambda: wmr.run(name)))
            with tempfile.TemporaryDirectory() as d:
                cli_t.append(timed(lambda: subprocess.run([a.wmr, "run", name, "--out", d + "/o", "--quiet"], check=True)))
        p, c = statistics.median(py_t), statistics.median(cli_t)
        print(f"   {name:<12} wmr.run {p:.3f} s, CLI {c:.3f} s: wmr.run takes {p / c:.2f}× the CLI's time")


if __name__ == "__main__":
    main()
