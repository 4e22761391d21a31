"""Memory kept by fault messages (docs/python.md, "Faults"): not a test; prints the resident set.

    python crates/wmr-py/benches/fault_memory.py

A Python controller raises a distinct 4 MB message at its first step; after one warm-up run,
60 more runs (the cause of each is kept by its wmr.Run). Each distinct fault message is kept for the life of the process (the simulator's
fault is a `&'static str`), so what each keeps is what grows the process. Linux only (reads
/proc/self/statm).
"""
import os

import wmr


def rss():
    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

calls = [0]

class Big:
    def __init__(self, params, context):
        pass
    def step(self, t, m):
        calls[0] += 1
        raise ValueError(f"{calls[0]:06d}" + "x" * (4 << 20))

wmr.register_controller("py_big", Big)
s = wmr.scenario("line")
s["simulation.duration"] = 0.01
s.add_controller("py_big", name="big")
s.keep_controllers(["big"])
wmr.run(s)
base = rss()
causes = [wmr.run(s)["big"].divergence["cause"] for _ in range(60)]
grew = rss() - base
print(f"RSS after the warm-up run {base / 2**20:.1f} MiB, after 60 more {(base + grew) / 2**20:.1f} MiB: +{grew / 2**20:.1f} MiB")
# For tests/test_faults.py: the growth in bytes, the longest cause, how many differ, the first.
print(grew, max(map(len, causes)), len(set(causes)))
print(causes[0][:100], causes[0][-200:])
