"""Hostile input and faults (issue 26, items 13–15): runs too large for memory, interrupts and
`sys.exit` inside a call, and commands the plant cannot take. Tests that could kill or hang the
interpreter run in a child process, bounded in time."""

import math
import os
import selectors
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import wmr

posix_only = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

# How long a child process may take, s: generous for a loaded 2-core machine, and the bound that
# turns a hang (an interrupt that is swallowed) into a failure.
CHILD_TIMEOUT = 120


def child(script, timeout=CHILD_TIMEOUT):
    """Runs `script` in a fresh interpreter: (exit status, stdout, stderr)."""
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def interrupted_child(script, timeout=CHILD_TIMEOUT):
    """Runs `script` in a fresh interpreter, sends it SIGINT once it has printed a line
    `inside` (plus a moment, so the signal lands in the simulation that follows) and returns
    (exit status, stdout, stderr); fails the test if it has not exited `timeout` s later."""
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    seen = ""
    try:
        with selectors.DefaultSelector() as sel:
            sel.register(proc.stdout, selectors.EVENT_READ)
            while "inside" not in seen:
                if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
                    raise subprocess.TimeoutExpired(proc.args, timeout)
                line = proc.stdout.readline()
                if line == "":
                    break  # the child ended without getting there
                seen += line
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"the child did not stop within {timeout} s of SIGINT; stderr: {err[-3000:]}")
    return proc.returncode, seen + out, err


def assert_interrupted(code, out, err):
    """The child ended on KeyboardInterrupt (its traceback, SIGINT's exit status), before the
    call returned, and never on a panic."""
    assert "KeyboardInterrupt" in err and "PanicException" not in err, err[-3000:]
    assert "returned" not in out
    assert code in (-signal.SIGINT, 128 + signal.SIGINT), (code, err[-3000:])


# A scenario whose first controller is the Python kind `py_probe` (registered by the child) and
# then the line's three built-in ones, each for `duration` s logged every `log_every` ticks.
PROBE_FIRST = """
    import wmr

    def probe_first(duration, log_every):
        s = wmr.scenario("line")
        s.update({"simulation.duration": duration, "simulation.log_every": log_every})
        text = s.to_toml().replace("[[controller]]", '[[controller]]\\nkind = "py_probe"\\nname = "probe"\\n\\n[[controller]]', 1)
        return wmr.Scenario.from_toml(text)
"""


def probe_script(body):
    """A child's script: `PROBE_FIRST`, then `body` (each dedented on its own)."""
    return textwrap.dedent(PROBE_FIRST) + textwrap.dedent(body)


def available_memory():
    """MemAvailable of /proc/meminfo, bytes (0 where the system does not say; wmr.run's default max_memory is then 4 GB)."""
    try:
        with open("/proc/meminfo") as f:
            return next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:"))
    except (OSError, StopIteration):
        return 0


def line_with(kind, scenario="line", **params):
    s = wmr.scenario(scenario)
    s.add_controller(kind, name="python", params=params)
    s.keep_controllers(["python"])
    return s


def columns_of(name):
    """The number of logged columns of each run of built-in scenario `name` (from a short run)."""
    s = wmr.scenario(name)
    s["simulation.duration"] = 0.01
    return {n: len(r.columns) for n, r in wmr.run(s).items()}


# ---- 13: a run too large for memory is refused with the estimate; rows can be thinned ----


def test_issue26_13_a_run_too_large_for_memory_raises_memory_error_not_an_abort():
    """The reported case: 10⁸ ticks of `line` (under the 10¹⁰ work guard) used to reserve every
    row up front and abort the interpreter (SIGABRT). It must raise MemoryError before running,
    with the estimate — rows × columns × 8 bytes, summed over the runs — and how to proceed."""
    rows = 10**8 + 1
    expected = rows * sum(columns_of("line").values()) * 8
    if available_memory() // 2 >= expected:
        pytest.skip(f"this machine could hold the run's {expected / 1e9:.0f} GB under the default max_memory")
    code, out, err = child(
        """
        import wmr
        s = wmr.scenario("line")
        s["simulation.duration"] = 1e5
        try:
            wmr.run(s)
        except MemoryError as e:
            print("MemoryError:", e)
        """
    )
    assert code == 0, f"exit status {code}: {err[-3000:]}"
    assert "MemoryError:" in out, out
    assert f"{expected / 1e9:.1f} GB" in out, (expected, out)
    assert f"{rows} rows" in out and "every=" in out and "max_memory=" in out, out


def test_issue26_13_every_keeps_every_kth_row_and_the_last():
    """`every=k` keeps the logged rows whose index is a multiple of k, plus the last one (as a
    decimated CSV does); the metrics are still those of every row; `columns=` keeps only the
    named columns, with the same values."""
    s = wmr.scenario("line")
    s["simulation.duration"] = 2.0
    full = wmr.run(s)
    thin = wmr.run(s, every=7)
    assert list(thin) == list(full)
    for name, run in full.items():
        n = len(run)
        keep = sorted(set(range(0, n, 7)) | {n - 1})
        assert len(thin[name]) == len(keep) and n == 2001
        assert thin[name].columns == run.columns
        for col in run.columns:
            np.testing.assert_array_equal(thin[name][col], run[col][keep], err_msg=f"{name}.{col}")
        assert thin[name].metrics == run.metrics
    some = wmr.run(s, every=7, columns=["t_s", "ex_m", "nn_w_norm"])
    assert some["kinematic_pd"].columns == ["t_s", "ex_m"] and some["nn"].columns == ["t_s", "ex_m", "nn_w_norm"]
    np.testing.assert_array_equal(some["nn"]["nn_w_norm"], thin["nn"]["nn_w_norm"])
    only_nn = wmr.run(s, every=7, columns=["nn_w_norm"])  # a run with none of them keeps no array, but its rows
    assert only_nn["computed_torque"].columns == [] and len(only_nn["computed_torque"]) == len(thin["computed_torque"])
    with pytest.raises(ValueError, match=r"every = 0: expected a whole number of logged rows ≥ 1"):
        wmr.run(s, every=0)
    with pytest.raises(ValueError, match=r"columns: \"no_such\" is not a column of any run \(columns: t_s, x_m"):
        wmr.run(s, columns=["t_s", "no_such"])


def test_issue26_13_the_memory_cap_is_checked_before_running():
    """A run over `max_memory` bytes is refused before anything runs, naming the estimate, the
    cap and how to proceed; thinning the rows with `every=` brings the same run under it."""
    s = wmr.scenario("line")
    s["simulation.duration"] = 20.0
    rows = 20001
    need = rows * sum(columns_of("line").values()) * 8
    with pytest.raises(MemoryError) as e:
        wmr.run(s, max_memory=need - 1)
    msg = str(e.value)
    assert f"{need / 1e9:.3f} GB" in msg or f"{need / 1e6:.1f} MB" in msg, msg
    assert f"max_memory = {need - 1}" in msg and "every=" in msg, msg
    runs = wmr.run(s, max_memory=need)  # exactly the estimate fits
    assert sum(len(r) * len(r.columns) * 8 for r in runs.values()) == need
    thin = wmr.run(s, every=2, max_memory=need // 2 + 100_000)
    assert len(thin["nn"]) == 10001


# ---- 14: KeyboardInterrupt, SystemExit and other BaseExceptions reach the caller ----


@posix_only
def test_issue26_14_ctrl_c_during_a_run_of_rust_controllers_raises_keyboard_interrupt():
    """SIGINT while the built-in controllers run (the first wmr.run of the process, each run
    10⁹ ticks, far longer than the bound) stops the call with KeyboardInterrupt — not a
    PanicException from numpy's lazily loaded API, not at the end of the runs."""
    code, out, err = interrupted_child(
        probe_script(
        """
        class Probe:
            def __init__(self, params, context):
                pass
            def step(self, t, m):
                print("inside", flush=True)
                raise ValueError("the probe's run ends here; the built-in runs follow")

        wmr.register_controller("py_probe", Probe)
        wmr.run(probe_first(1e6, 100_000))
        print("returned", flush=True)
        """
        )
    )
    assert_interrupted(code, out, err)


@posix_only
def test_issue26_14_ctrl_c_during_compare_stops_the_call_and_writes_nothing(tmp_path):
    """SIGINT during wmr.compare of built-in controllers only (the CLI's code, on rayon's
    threads, which never looks for signals) stops the call with KeyboardInterrupt long before
    the study ends, and leaves no output folder: its runs stop at their next logged row."""
    out = tmp_path / "study"
    code, stdout, err = interrupted_child(
        f"""
        import wmr
        s = wmr.scenario("line")
        s["simulation.duration"] = 600.0
        print("inside", flush=True)
        wmr.compare(s, out={str(out)!r}, replicates=40, sweep_replicates=0, figures=False, cache={str(tmp_path / "cache")!r})
        print("returned", flush=True)
        """
    )
    assert_interrupted(code, stdout, err)
    assert not out.exists(), "a stopped study left its folder"
    assert not [p.name for p in tmp_path.iterdir() if "wmr-new" in p.name], "a stopped study left its staging folder"


@posix_only
def test_issue26_14_ctrl_c_during_a_sweep_keeps_what_it_wrote_and_resumes(tmp_path):
    """SIGINT during wmr.sweep raises KeyboardInterrupt; the runs file keeps only whole points
    (no row of a run cut short), and the same call then resumes to the file of an uninterrupted
    sweep."""
    base = tmp_path / "base.toml"
    base.write_text('name = "b"\n[simulation]\nduration = 100.0\n[[controller]]\nkind = "kinematic_pd"\nname = "pd"\n')
    sweep = tmp_path / "sw.toml"
    sweep.write_text('base = "base.toml"\n[[axis]]\nkey = "robot.platform_mass"\nvalues = [' + ", ".join(str(10 + i / 100) for i in range(300)) + "]\n")
    out = tmp_path / "out"
    script = f"""
        import wmr
        print("inside", flush=True)
        wmr.sweep({str(sweep)!r}, out={str(out)!r}, threads=2, report=False)
        print("returned", flush=True)
        """
    code, stdout, err = interrupted_child(script)
    assert_interrupted(code, stdout, err)
    partial = out / "runs.csv.partial"
    assert not (out / "runs.csv").exists(), "the interrupted sweep finished anyway (make it longer)"
    rows = partial.read_text().splitlines()[2:] if partial.exists() else []
    assert all(",completed," in r for r in rows), [r for r in rows if ",completed," not in r][:3]
    resumed = wmr.sweep(str(sweep), out=out, threads=2, report=False)
    assert resumed.completed
    whole = wmr.sweep(str(sweep), out=tmp_path / "whole", threads=1, report=False)
    assert (out / "runs.csv").read_bytes() == (tmp_path / "whole" / "runs.csv").read_bytes()


@posix_only
def test_issue26_14_ctrl_c_in_a_python_controller_stops_the_call():
    """SIGINT while a Python controller's `step` runs raises KeyboardInterrupt there; it must
    stop the whole call (not end that run as a fault and go on with the others)."""
    code, out, err = interrupted_child(
        probe_script(
        """
        class Probe:
            def __init__(self, params, context):
                self.said = False
            def step(self, t, m):
                if not self.said:
                    print("inside", flush=True)
                    self.said = True
                return wmr.torque(0.0, 0.0)

        wmr.register_controller("py_probe", Probe)
        wmr.run(probe_first(1e5, 100_000))
        print("returned", flush=True)
        """
        )
    )
    assert_interrupted(code, out, err)


def test_issue26_14_sys_exit_in_a_controller_exits_with_its_status():
    code, out, err = child(
        """
        import sys, wmr

        class Quits:
            def __init__(self, params, context):
                pass
            def step(self, t, m):
                if t >= 0.1:
                    sys.exit(3)
                return wmr.torque(0.0, 0.0)

        wmr.register_controller("py_quits", Quits)
        s = wmr.scenario("line")
        s.add_controller("py_quits", name="python")
        wmr.run(s)
        print("continued")
        """
    )
    assert code == 3 and "continued" not in out, (code, out, err[-3000:])


class Stop(BaseException):
    """A BaseException that is not an Exception, as KeyboardInterrupt and SystemExit are."""


class Stops:
    def __init__(self, params, context):
        pass

    def step(self, t, m):
        if t >= 0.1:
            raise Stop("by design")
        return wmr.torque(0.0, 0.0)


def test_issue26_14_a_base_exception_reaches_the_caller_of_every_entry_point():
    """Raised by a Python controller, in `wmr.run` (this thread) and in `wmr.compare` (rayon's
    worker threads), it ends the call with that very exception; the next call runs normally."""
    wmr.register_controller("py_stops", Stops)
    with pytest.raises(Stop, match="by design"):
        wmr.run(line_with("py_stops"))
    s = wmr.scenario("line")
    s["name"] = "line_stops"
    s.add_controller("py_stops", name="python")
    with pytest.raises(Stop, match="by design"):
        wmr.compare([s], replicates=2, sweep_replicates=0, figures=False, logs="none", extra_rows=False)
    # Nothing is left pending: the next call completes.
    s.keep_controllers(["computed_torque"])
    assert wmr.run(s)["computed_torque"].status == "completed"


def test_issue26_14_numpy_is_loaded_when_wmr_is_imported():
    """numpy's array API is loaded at import, so a pending interrupt cannot hit its lazy import
    when the first run's arrays are made (which panicked: `Failed to access NumPy array API
    capsule`)."""
    code, out, err = child("import sys, wmr\nprint('numpy' in sys.modules)")
    assert code == 0 and out.strip() == "True", (out, err)


# ---- 15: commands the plant cannot take; bounded fault messages ----


class Returns:
    """Returns `params["command"]` with `params["value"]` (a float, or "nan"/"inf") as its first
    number from t = 0.5 s on, and zero before."""

    def __init__(self, params, context):
        self.make = getattr(wmr, params["command"])
        self.value = float(params["value"])

    def step(self, t, m):
        return self.make(self.value, 0.0) if t >= 0.5 else self.make(0.0, 0.0)


@pytest.mark.parametrize(
    "command, value, scenario, words",
    [
        ("torque", "nan", "line", "controller command torque [NaN, 0] N·m is not finite"),
        ("velocity", "-inf", "line", "controller command velocity [-inf, 0] (m/s, rad/s) is not finite"),
        ("voltage", "inf", "motors", "controller command voltage [inf, 0] V is not finite"),
    ],
)
def test_issue26_15_a_non_finite_command_is_reported_as_that_command(command, value, scenario, words):
    """The run stops at the tick of the command (not one later, as a non-finite state), with
    the command's kind and value in the cause; that tick is not logged."""
    wmr.register_controller("py_returns", Returns)
    run = wmr.run(line_with("py_returns", scenario, command=command, value=value))["python"]
    assert run.status == "diverged"
    assert run.divergence["t"] == pytest.approx(0.5) and len(run) == 500
    assert run.divergence["cause"] == words
    assert all(math.isfinite(x) for x in run.divergence["state"])


def test_issue26_15_a_voltage_command_without_motors_is_a_fault():
    """`wmr.voltage` on a robot without `[motors]` used to be applied as torque and complete;
    it stops the run at t = 0. With motors the same command is applied as voltages."""
    wmr.register_controller("py_returns", Returns)
    run = wmr.run(line_with("py_returns", command="voltage", value=1.0))["python"]
    assert run.status == "diverged" and run.divergence["t"] == 0.0 and len(run) == 0
    assert run.divergence["cause"].startswith("controller commanded motor voltages [0, 0] V, but the robot has no [motors]")
    with_motors = wmr.run(line_with("py_returns", "motors", command="voltage", value=1.0))["python"]
    assert with_motors.status == "completed"
    assert np.all(with_motors["u_r_V"][with_motors["t_s"] >= 0.5] == 1.0)


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="reads the resident set size from /proc")
def test_issue26_15_fault_messages_do_not_accumulate():
    """60 runs whose Python controller raises a distinct 4 MB message: each cause is cut to a
    bounded length that says so, and the process's resident memory grows by far less than the
    240 MB that keeping every message would take."""
    bench = Path(__file__).resolve().parents[1] / "benches" / "fault_memory.py"
    code, out, err = child(bench.read_text())
    assert code == 0, err[-3000:]
    out = out.split("\n", 1)[1]  # after the line for readers
    grew, longest, distinct = map(int, out.split("\n")[0].split())
    assert distinct == 60, out  # each message keeps its own start
    assert longest <= 1200, longest
    # The start of the message, then the mark of the cut with the message's full length.
    assert out.split("\n")[1].startswith("controller fault: Python controller `py_big`: ValueError: 000002xxx"), out  # 1: warm-up
    assert f"… [cut: the first 1000 of {len('ValueError: ') + 6 + (4 << 20)} bytes]" in out, out
    assert grew < 50 * 2**20, f"resident memory grew by {grew / 2**20:.0f} MiB over 60 runs"
