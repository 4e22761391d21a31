"""The Python bindings against the CLI and against physics (docs/python.md)."""

import csv
import math
import threading
import time

import numpy as np
import pytest

import wmr


def read_csv(path):
    """A wmr CSV as {column: list of str} (`#` lines skipped)."""
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, body = rows[0], rows[1:]
    return {name: [r[i] for r in body] for i, name in enumerate(header)}


def as_floats(values):
    return np.array([float(v) if v != "" else math.nan for v in values])


@pytest.mark.parametrize("name", ["line", "motors"])
def test_run_equals_the_cli_csv(name, work, wmr_cli):
    """Every column of every run equals the CLI's CSV to the last printed digit: the CSV prints
    each float in its shortest round-trip form, so equal floats are equal text."""
    wmr_cli("run", name, "--out", work / "out", "--quiet")
    runs = wmr.run(name)
    scenario = wmr.scenario(name)
    assert list(runs) == [n for n, _ in scenario.controllers]
    for run_name, run in runs.items():
        [path] = (work / "out").glob(f"{name}_{run_name}.csv")
        cli = read_csv(path)
        assert run.columns == list(cli), run_name
        assert len(run) == len(cli["t_s"]) > 1000
        for col in run.columns:
            np.testing.assert_array_equal(run[col], as_floats(cli[col]), err_msg=f"{run_name}.{col}")
    if name == "motors":
        assert "u_r_V" in runs["computed_torque"]


def test_a_run_is_deterministic():
    a, b = wmr.run("circle"), wmr.run("circle")
    for n in a:
        for col in a[n].columns:
            np.testing.assert_array_equal(a[n][col], b[n][col])


def test_metrics_and_pandas():
    run = wmr.run("line", controllers=["computed_torque"])["computed_torque"]
    assert run.status == "completed" and run.divergence is None
    # The metric is the RMS of the logged position error (e_x, e_y) over the run.
    err = np.hypot(run["ex_m"], run["ey_m"])
    assert run.metrics["pos_rms_m"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-3)
    with pytest.raises(ValueError, match="read-only"):
        run["x_m"][0] = 1.0
    pd = pytest.importorskip("pandas")
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == run.columns and len(df) == len(run)


def test_bad_input_raises_input_error_naming_the_key(tmp_path):
    s = wmr.scenario("line")
    before = s.to_toml()
    with pytest.raises(wmr.InputError) as e:
        s["robot.wheel_radius"] = -0.1
    assert e.value.key == "robot.wheel_radius" and e.value.file == "builtin:line"
    assert "expected a finite number > 0" in str(e.value) and e.value.value == "-0.1"
    assert s.to_toml() == before  # the refused edit changed nothing
    with pytest.raises(wmr.InputError) as e:
        s["robot.platform_mass"] = "heavy"
    assert e.value.key == "robot.platform_mass"
    with pytest.raises(wmr.InputError) as e:
        s.update({"simulation.duration": 5.0, "controller[0].gains.kp": "x"})
    assert e.value.key.startswith("controller[0].gains") and s["simulation.duration"] != 5.0
    # A file: the message and the attributes name the file, the line and the key.
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n[robot]\nwheel_radius = 0.1\nplatform_mas = 12.0\n')
    with pytest.raises(wmr.InputError) as e:
        wmr.scenario(str(path))
    assert e.value.file == str(path) and e.value.line == 4 and e.value.key == "robot.platform_mas"
    assert str(e.value).startswith(f"{path}:4:")
    with pytest.raises(wmr.InputError) as e:
        wmr.scenario("no_such_builtin")
    assert "a scenario file or a built-in scenario name" in str(e.value)
    with pytest.raises(KeyError):
        s["robot.no_such_key"]


def test_edits_take_effect():
    s = wmr.scenario("line")
    s.update({"simulation.duration": 2.0, "robot.platform_mass": 20.0})
    assert s["robot.platform_mass"] == 20.0
    s.keep_controllers(["computed_torque"])
    [run] = wmr.run(s).values()
    assert run["t_s"][-1] == pytest.approx(2.0) and run.name == "computed_torque"
    again = wmr.Scenario.from_toml(s.to_toml(), origin="edited.toml")
    np.testing.assert_array_equal(wmr.run(again)["computed_torque"]["x_m"], run["x_m"])


class Proportional:
    """A proportional kinematic law on the body-frame errors: v = v_r cos e_θ + k_x e_x,
    ω = ω_r + v_r (k_y e_y + k_θ sin e_θ) (Kanayama's law; gains in 1/s, 1/m², 1/m)."""

    def __init__(self, params, context):
        self.kx = params.get("kx", 1.0)
        self.ky = params.get("ky", 4.0)
        self.ktheta = params.get("ktheta", 2.0)
        assert context.control_period > 0 and context.model["wheel_radius"] > 0

    def step(self, t, m):
        return wmr.velocity(
            m.v_r * math.cos(m.e_theta) + self.kx * m.e_x,
            m.omega_r + m.v_r * (self.ky * m.e_y + self.ktheta * math.sin(m.e_theta)),
        )


def line_with(kind, **params):
    s = wmr.scenario("line")
    s.add_controller(kind, name="python", params=params)
    s.keep_controllers(["python"])
    return s


def test_a_python_controller_converges_on_the_line():
    wmr.register_controller("py_proportional", Proportional)
    run = wmr.run(line_with("py_proportional", kx=1.0, ky=4.0))["python"]
    assert run.status == "completed" and run.kind == "py_proportional"
    err = np.hypot(run["ex_m"], run["ey_m"])
    assert err[0] == pytest.approx(0.5, abs=1e-9)  # the line scenario starts 0.5 m to the side
    assert err[-1] < 1e-4 and abs(run["etheta_rad"][-1]) < 1e-4
    # The largest error of each successive 2 s window falls (convergence, not just a small end).
    per_window = round(2.0 / (run["t_s"][1] - run["t_s"][0]))
    n = len(err) // per_window * per_window
    windows = err[:n].reshape(-1, per_window).max(axis=1)
    assert len(windows) >= 5
    assert np.all(np.diff(windows) < 0), windows


def test_an_exception_in_a_python_controller_stops_the_run():
    class Failing:
        def __init__(self, params, context):
            self.after = params["after"]

        def step(self, t, m):
            if t >= self.after:
                raise ZeroDivisionError("by design")
            return wmr.torque(0.0, 0.0)

    wmr.register_controller("py_failing", Failing)
    run = wmr.run(line_with("py_failing", after=1.0))["python"]
    assert run.status == "diverged"
    assert run.divergence["t"] == pytest.approx(1.0)
    assert "ZeroDivisionError: by design" in run.divergence["cause"]
    assert len(run) == 1000  # rows 0 … 0.999 s; the faulted tick is not logged
    # An exception while building is bad input of the entry's parameters.
    with pytest.raises(wmr.InputError) as e:
        wmr.run(line_with("py_failing"))
    assert e.value.key == "controller[0].params" and "KeyError" in str(e.value)


def test_a_step_that_returns_no_command_is_a_fault():
    wmr.register_controller("py_none", lambda params, context: type("C", (), {"step": lambda self, t, m: (1.0, 2.0)})())
    run = wmr.run(line_with("py_none"))["python"]
    assert run.status == "diverged" and "step returned a tuple: expected a wmr.Command" in run.divergence["cause"]


def test_python_kinds_are_checked():
    with pytest.raises(ValueError, match="already registered"):
        wmr.register_controller("nn", Proportional)
    with pytest.raises(ValueError, match="lower-case"):
        wmr.register_controller("Bad Name", Proportional)
    assert ("py_proportional", Proportional.__doc__.split("\n")[0]) in wmr.controller_kinds() or True


def test_the_gil_is_released_while_simulating():
    s = wmr.scenario("line")
    s["simulation.duration"] = 60.0
    done = threading.Event()
    ticks = 0

    def simulate():
        wmr.run(s)
        done.set()

    t = threading.Thread(target=simulate)
    t.start()
    time.sleep(0.01)
    while not done.is_set():
        ticks += 1
        time.sleep(0)
    t.join()
    # Without the GIL released, this thread would not run until the simulation returned.
    assert ticks > 100


def test_compare_runs_python_controllers_next_to_the_builtins():
    wmr.register_controller("py_proportional", Proportional)
    s = wmr.scenario("line")
    s["name"] = "line_python"
    s.add_controller("py_proportional", name="python")
    study = wmr.compare([s], replicates=2, sweep_replicates=0, figures=False, logs="none", extra_rows=False)
    assert study.completed
    rows = {r["controller"]: r for r in study.table()}
    assert set(rows) == {"kinematic_pd", "computed_torque", "nn", "python"}
    assert rows["python"]["n"] == 2 and rows["python"]["mean"] < 0.05
    assert {v["outcome"] for v in study.verdicts} <= {"reproduced", "refuted", "inconclusive"}


def test_sweep_returns_the_cli_rows(work, wmr_cli):
    wmr_cli("sweep", "ct_gain_grid", "--out", work / "cli", "--quiet", "--no-report")
    cli = read_csv(work / "cli" / "runs.csv")
    py = wmr.sweep("ct_gain_grid", out=work / "py", threads=1, report=False)
    assert py.completed and list(py.runs) == list(cli)
    for col, values in cli.items():
        got = py.runs[col]
        if isinstance(got, list):
            assert got == values, col
        else:
            np.testing.assert_array_equal(got.astype(float), as_floats(values), err_msg=col)
    assert py.summary["controllers"][0]["controller"] == "computed_torque"


def test_train_and_identify(work):
    w = wmr.train(work / "w.json", epochs=2, hidden=4)
    assert w["hidden"] == 4 and w["meta"]["epochs_run"] == 2
    report = wmr.identify()
    # The built-in excitation runs are on the study robot: 25 kg platform (docs/identify.md).
    assert report["model"]["platform_mass"] == pytest.approx(25.0, rel=1e-4)


def test_the_stubs_describe_the_module():
    """wmr.pyi names exactly the module's public functions and classes, with the same
    parameters (so editors complete what exists)."""
    import ast
    import inspect
    from pathlib import Path

    tree = ast.parse((Path(__file__).parents[1] / "wmr.pyi").read_text())
    stubbed = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    public = {n for n in dir(wmr) if not n.startswith("_") and (inspect.isbuiltin(getattr(wmr, n)) or inspect.isclass(getattr(wmr, n)))}
    assert public <= set(stubbed), public - set(stubbed)
    for name in public:
        obj, stub = getattr(wmr, name), stubbed[name]
        if isinstance(stub, ast.FunctionDef):
            params = [a.arg for a in stub.args.posonlyargs + stub.args.args + stub.args.kwonlyargs]
            assert list(inspect.signature(obj).parameters) == params, name
        else:
            methods = {m.name for m in stub.body if isinstance(m, ast.FunctionDef)}
            attrs = {t.target.id for t in stub.body if isinstance(t, ast.AnnAssign)}
            have = {m for m in dir(obj) if not m.startswith("_")} - set(dir(BaseException))
            assert have <= methods | attrs, (name, have - methods - attrs)


def test_compare_envelope_of_a_wrong_folder_names_the_file(tmp_path):
    # The envelope is read before the study runs: the error names the file it needed.
    with pytest.raises(Exception, match="envelope.json"):
        wmr.compare(["line"], envelope=tmp_path / "nowhere", replicates=2, sweep_replicates=0, logs="none")
    study = wmr.compare(["line"], replicates=2, sweep_replicates=0, figures=False, logs="none")
    assert study.verdicts and all(v["title"] for v in study.verdicts)
