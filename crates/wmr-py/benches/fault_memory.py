"""Memory kept by fault messages (docs/python.md, "Faults"): not a test; prints the resident set.

    python crates/wmr-py/benches/fault_memory.py

A Python controller raises a distinct 4 MB message at its first step; after one warm-up run,
60 more runs. Each distinct fault message is kept for the life of the process (the simulator's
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
for _ in range(60):
    wmr.run(s)
print(f"RSS after the warm-up run {base / 2**20:.1f} MiB, after 60 more {rss() / 2**20:.1f} MiB: +{(rss() - base) / 2**20:.1f} MiB")
