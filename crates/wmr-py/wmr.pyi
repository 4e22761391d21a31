"""Type stubs of the `wmr` module (trajectory-tracking control of wheeled mobile robots).

Units follow the CLI's: SI throughout (m, s, rad, N·m, V, A, kg); every logged column's name ends
in its unit (`x_m`, `omegar_radps`, `tau_r_Nm`). docs/python.md is the guide.
"""

from os import PathLike
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Protocol, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

HEADLINE: str
"""The study's headline metric: `pos_rms_after_transient_m` (RMS position error after the transient, m)."""

StrPath = Union[str, "PathLike[str]"]

class InputError(ValueError):
    """Bad input: the CLI's message (`file:line:column: key `…` = value: expected …`).

    The attributes describe the first problem (None where unknown: a value set from Python has
    no line); `issues` lists every problem as dicts with the same keys.
    """

    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    key: Optional[str]
    value: Optional[str]
    expected: Optional[str]
    issues: list[dict[str, Any]]

class Error(RuntimeError):
    """A failure that is not bad input (output that cannot be written, training that cannot run)."""

class Scenario:
    """A validated scenario (docs/scenarios.md), edited by key path with the checks of a file.

    `s["robot.platform_mass"]` reads a key; `s["robot.platform_mass"] = 12.5` sets one (the whole
    scenario is checked again; a bad edit raises `InputError` and changes nothing).
    """

    @staticmethod
    def from_toml(text: str, origin: str = "<string>", base_dir: StrPath = ".") -> Scenario:
        """A scenario from TOML text; `origin` names it in messages, `base_dir` anchors relative paths."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def origin(self) -> str:
        """The file it was read from, or `builtin:NAME`."""
    @property
    def controllers(self) -> list[tuple[str, str]]:
        """`(run name, kind)` of each controller, in order."""
    def __getitem__(self, key: str) -> Any:
        """The value at a key path (`controller[1].gains.k4[0]`); tables are dicts. KeyError if absent."""
    def __setitem__(self, key: str, value: Any) -> None: ...
    def update(self, values: Mapping[str, Any]) -> None:
        """Sets several keys at once, checked together; nothing changes if one is refused."""
    def add_controller(self, kind: str, name: Optional[str] = None, params: Optional[Mapping[str, Any]] = None) -> None:
        """Appends a controller entry (`params`: a registered kind's `[controller.params]`, or a
        built-in kind's own keys such as `gains`, `kinematic`, `network`)."""
    def keep_controllers(self, names: Sequence[str]) -> None:
        """Removes every controller whose run name is not in `names`."""
    def to_toml(self) -> str:
        """The whole scenario as TOML, every default written out."""
    def save(self, path: StrPath) -> None:
        """Writes `to_toml()` to `path` atomically."""
    def copy(self) -> Scenario: ...
    def __copy__(self) -> Scenario: ...

def scenario(name_or_path: Union[StrPath, Scenario]) -> Scenario:
    """Loads a scenario: a TOML file or a built-in name (`scenarios()`)."""

def scenarios() -> list[tuple[str, str]]:
    """The built-in scenarios: `(name, description)`."""

class Run:
    """One controller's run: every logged column as a float64 numpy array (docs/output.md)."""

    name: str
    kind: str
    status: str
    """`"completed"` or `"diverged"`."""
    divergence: Optional[dict[str, Any]]
    """For a diverged run `{"t": s, "cause": str, "state": [x, y, θ, v, ω, i_R, i_L]}`."""
    metrics: dict[str, Optional[float]]
    """Metrics over every logged row (docs/metrics.md); None where undefined."""
    @property
    def columns(self) -> list[str]: ...
    def __getitem__(self, column: str) -> npt.NDArray[np.float64]:
        """One column (a read-only array: copy it to change it)."""
    def __contains__(self, column: str) -> bool: ...
    def __len__(self) -> int: ...
    def arrays(self) -> dict[str, npt.NDArray[np.float64]]: ...
    def to_pandas(self) -> Any:
        """The log as a pandas.DataFrame (needs pandas)."""

def run(
    scenario: Union[StrPath, Scenario],
    controllers: Optional[Sequence[str]] = None,
    cache: StrPath = ".wmr-cache",
    allow_long: bool = False,
    *,
    every: int = 1,
    columns: Optional[Sequence[str]] = None,
    max_memory: Optional[int] = None,
) -> dict[str, Run]:
    """Runs every controller (or those named) of a scenario: `{run name: Run}`, the rows and
    values `wmr run` writes. Runs without the GIL.

    `every=k` keeps every k-th logged row and the last (the metrics are those of every row);
    `columns` keeps only the named columns (each run those it has). Before anything runs, the
    arrays' size — rows × columns × 8 bytes over the runs — is checked against `max_memory`
    (bytes; default half the memory the system has available): above it, `MemoryError` with
    the estimate and how to proceed. Ctrl-C, and a `KeyboardInterrupt` or `SystemExit` (any
    `BaseException` that is not an `Exception`) raised by a Python controller, stop the call
    and are raised by it."""

class Measurement:
    """What a Python controller's `step(t, measurement)` receives (SI units)."""

    t: float
    """Tick time, s."""
    dt: float
    """Control period, s."""
    x: float
    y: float
    theta: float
    """Measured pose: m, m, rad (continuous)."""
    v: float
    omega: float
    """Measured body velocities: m/s, rad/s."""
    x_r: float
    y_r: float
    theta_r: float
    v_r: float
    omega_r: float
    v_dot_r: float
    omega_dot_r: float
    """The reference: pose (m, m, rad), velocities (m/s, rad/s), accelerations (m/s², rad/s²)."""
    e_x: float
    e_y: float
    e_theta: float
    """Body-frame tracking error of the measured pose (Kanayama): m, m, rad wrapped to (−π, π]."""

class Command:
    """A command held over one control period."""

    @property
    def kind(self) -> str:
        """`"torque"`, `"velocity"` or `"voltage"`."""
    @property
    def values(self) -> tuple[float, float]: ...

def torque(tau_r: float, tau_l: float) -> Command:
    """Wheel torques (τ_R, τ_L), N·m."""

def velocity(v: float, omega: float) -> Command:
    """Body velocities (v m/s, ω rad/s), tracked by the simulator's wheel-speed loops."""

def voltage(u_r: float, u_l: float) -> Command:
    """Motor voltages (u_R, u_L), V: only for robots with `[motors]` (on one without, the run
    stops as diverged at that tick, as it does for any command that is not finite)."""

class Context:
    """What a Python controller's factory receives besides its parameters."""

    control_period: float
    """s."""
    seed: int
    base_dir: str
    model: dict[str, Any]
    """The nominal robot (`[robot]` overridden by `[model]`), by the scenario's keys."""

class Controller(Protocol):
    """What a factory given to `register_controller` returns (for type checkers; not in the module)."""

    def step(self, t: float, measurement: Measurement) -> Command: ...

def register_controller(
    kind: str,
    factory: Callable[[dict[str, Any], Context], Controller],
    description: Optional[str] = None,
) -> None:
    """Registers a Python controller as kind `kind` for scenarios parsed from now on."""

def controller_kinds() -> list[tuple[str, str]]:
    """Every kind a scenario may name: `(kind, description)`."""

class Study:
    """The files of `wmr compare`, read back."""

    out: Path
    completed: bool
    metrics: list[dict[str, Any]]
    statistics: list[dict[str, Any]]
    verdicts: list[dict[str, Any]]
    replicates: dict[str, Union[npt.NDArray[Any], list[str]]]
    differences: dict[str, Union[npt.NDArray[Any], list[str]]]
    pareto: dict[str, Union[npt.NDArray[Any], list[str]]]
    def table(self, metric: str = ...) -> list[dict[str, Any]]:
        """Per scenario and controller: n, mean, std, median, p5, p95 of `metric` and the 95 %
        interval of the paired difference to the reference row (`diff_ci95`)."""

def compare(
    scenarios: Optional[Union[StrPath, Scenario, Iterable[Union[StrPath, Scenario]]]] = None,
    out: Optional[StrPath] = None,
    *,
    replicates: int = 20,
    seed: int = 1,
    sweep_replicates: int = 3,
    extra_rows: bool = True,
    failure_share: float = 0.05,
    trajectories: Optional[StrPath] = None,
    envelope: Optional[StrPath] = None,
    figures: bool = True,
    logs: str = "decimated",
    cache: StrPath = ".wmr-cache",
    retrain: bool = False,
    force: bool = False,
    allow_long: bool = False,
    allow_large_logs: bool = False,
) -> Study:
    """The seed study (`wmr compare`); `out=None`: a temporary folder removed with the result."""

class SweepResult:
    """The files of `wmr sweep`, read back."""

    out: Path
    completed: bool
    runs: dict[str, Union[npt.NDArray[Any], list[str]]]
    summary: Optional[dict[str, Any]]

def sweep(
    sweep: StrPath,
    out: Optional[StrPath] = None,
    *,
    threads: Optional[int] = None,
    shard: Optional[str] = None,
    force: bool = False,
    allow_long: bool = False,
    report: bool = True,
) -> SweepResult:
    """A grid or Monte-Carlo sweep (`wmr sweep`); rows independent of `threads`."""

def train(
    out: StrPath,
    *,
    robot: str = "study_line",
    csv: Sequence[StrPath] = (),
    settings: Optional[StrPath] = None,
    hidden: Optional[int] = None,
    epochs: Optional[int] = None,
    seed: Optional[int] = None,
    force: bool = False,
    strict: bool = False,
    allow_long: bool = False,
) -> Optional[dict[str, Any]]:
    """Offline training of the NN (`wmr train`): the weight file written to `out`, as a dict
    (`meta` holds the RMSEs), or None when `strict` refused the weights."""

def identify(
    logs: Sequence[StrPath] = (),
    *,
    robot: str = "study_line",
    out: Optional[StrPath] = None,
    smoothing: Optional[float] = None,
    block_duration: Optional[float] = None,
    force: bool = False,
) -> dict[str, Any]:
    """Least-squares identification of m, I, m_c d and wheel friction (`wmr identify`): the report."""

def cli(args: Sequence[StrPath]) -> int:
    """Runs `wmr ARGS…` in this process (with the registered Python kinds); the exit status."""
