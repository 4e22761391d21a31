"""Quickstart: the seed study from Python, one figure, and a controller written in Python.

    python3 -m pip install ./crates/wmr-py matplotlib
    python3 examples/python/quickstart.py [OUT]      # OUT: folder for the figure (default wmr-quickstart)

1. `wmr.compare()` reproduces the seed study (the CLI's `wmr compare`: the study's three
   scenarios, 20 paired replicates each, gain sweeps, verdicts) and prints its table: the RMS
   position error after the transient per scenario and controller, with the 95 % interval of
   the paired difference to the NN.
2. `wmr.run("study_eight")` gives every logged column as numpy arrays; matplotlib draws the
   paths and the position errors into OUT/study_eight.png.
3. A proportional kinematic law written in Python runs next to the built-in controllers.
"""

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import wmr  # noqa: E402


def fmt(x):
    return "-" if x is None else f"{x:.3g}"


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)

    # 1. The study's table.
    study = wmr.compare(figures=False, logs="none")
    print(f"RMS position error after the transient [m] ({wmr.HEADLINE}), over the replicates")
    print(f"{'scenario':<16} {'controller':<31} {'role':<11} {'n':>3} {'mean':>9} {'std':>9} {'p5':>9} {'p95':>9}  minus nn: 95 % CI")
    for r in study.table():
        ci = "-" if r["diff_ci95"] is None else f"[{fmt(r['diff_ci95'][0])}, {fmt(r['diff_ci95'][1])}]"
        print(
            f"{r['scenario']:<16} {r['controller']:<31} {r['role']:<11} {r['n']:>3} {fmt(r['mean']):>9} {fmt(r['std']):>9} "
            f"{fmt(r['p5']):>9} {fmt(r['p95']):>9}  {ci}"
        )
    print()
    for v in study.verdicts:
        print(f"[{v['outcome'].upper()}] {v['claim']}")

    # 2. One figure from the arrays of a run.
    runs = wmr.run("study_eight")
    fig, (ax_path, ax_err) = plt.subplots(1, 2, figsize=(13, 4.8), layout="constrained")
    first = next(iter(runs.values()))
    ax_path.plot(first["xr_m"], first["yr_m"], "k--", lw=1, label="reference")
    for name, run in runs.items():
        ax_path.plot(run["x_m"], run["y_m"], lw=1, label=name)
        ax_err.semilogy(run["t_s"], np.hypot(run["ex_m"], run["ey_m"]) + 1e-12, lw=1, label=name)
    ax_path.set(xlabel="x [m]", ylabel="y [m]", title="study_eight: paths", aspect="equal")
    ax_err.set(xlabel="t [s]", ylabel="position error [m]", title="position error")
    fig.legend(*ax_path.get_legend_handles_labels(), loc="outside right upper", fontsize=8)
    fig.savefig(out / "study_eight.png", dpi=120)
    print(f"\nwrote {out / 'study_eight.png'}")

    # 3. A controller written in Python, registered as a kind and run next to the built-ins.
    class Proportional:
        """Kanayama's kinematic law: v = v_r cos e_θ + k_x e_x, ω = ω_r + v_r (k_y e_y + k_θ sin e_θ)."""

        def __init__(self, params, context):
            self.kx, self.ky, self.ktheta = params.get("kx", 1.0), params.get("ky", 4.0), params.get("ktheta", 2.0)

        def step(self, t, m):
            return wmr.velocity(
                m.v_r * math.cos(m.e_theta) + self.kx * m.e_x,
                m.omega_r + m.v_r * (self.ky * m.e_y + self.ktheta * math.sin(m.e_theta)),
            )

    wmr.register_controller("proportional", Proportional)
    s = wmr.scenario("study_line")
    s.add_controller("proportional", name="python_p", params={"kx": 1.0, "ky": 4.0})
    for name, run in wmr.run(s).items():
        print(f"study_line  {name:<31} {run.status:<10} RMS error after the transient {fmt(run.metrics[wmr.HEADLINE])} m")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "wmr-quickstart"))
