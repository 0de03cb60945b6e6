"""AMCA adaptive visual servoing from Python: the simulator, the arm model and the controller.

The numbers come from the project's Rust crates (the ``amca._amca`` native module); this
package only shapes arguments and results. Quick start::

    import amca
    run = amca.run("scenarios/paper.toml")          # or TOML text, or a dict
    print(run.summary["final_abs_error"])          # summary.json as a dict
    t, e1 = run["t"], run["e1"]                    # run.csv columns as numpy arrays
    m = amca.model(q=[0.3, -0.2], qd=[0.1, 0.0])   # H, C, g, D, Hdot, J, theta, Y, ...

Functions and classes:

* :func:`run` -- simulate a scenario (the GIL is released); returns a :class:`Run`.
* :func:`model` -- the arm model at one state (the keys of ``amca model --json``).
* :func:`sweep` -- run a sweep file in parallel; the rows of ``runs.csv``.
* :func:`check` -- a scenario resolved, with its discrete-time margins (``amca check``).
* :func:`tune` -- gains by the tuning rules that meet every safe margin (``amca tune``).
* :func:`identify` -- the arm's base parameters θ from its logs (``amca identify``).
* :func:`calibrate` -- the camera (α_λ, φ, O_C) from the frames of logs (``amca calibrate``).
* :class:`Controller` -- the scenario's control law and desired path, one measurement at a
  time, to drive a real robot or another simulator from Python; ``step(t, q, qd, y,
  frame_time)`` returns a :class:`Step` (the volts to apply and every signal).
* :class:`Plant` -- the scenario's true arm, amplifiers and camera, integrated as the
  simulator does (to close the loop around :class:`Controller` in Python).
* :class:`ScenarioError` -- bad input (a :class:`ValueError`); the message names every
  invalid TOML path.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _amca
from ._amca import Controller, Plant, ScenarioError, Step

#: The package's version (the Rust workspace's, as in the wheel's metadata).
__version__: str = _amca.__version__

__all__ = [
    "DEFAULT_SCENARIO_TOML",
    "__version__",
    "Controller",
    "Plant",
    "Run",
    "Step",
    "ScenarioError",
    "Checked",
    "Tuned",
    "calibrate",
    "check",
    "excite",
    "from_urdf",
    "identify",
    "model",
    "tune",
    "run",
    "sweep",
]

#: The default scenario (the spec's reference task) as commented TOML, as ``amca scenario``
#: prints it. An empty scenario means exactly this.
DEFAULT_SCENARIO_TOML: str = _amca.DEFAULT_SCENARIO_TOML

ScenarioLike = Union[str, "os.PathLike[str]", Mapping[str, Any], None]
Overrides = Union[Mapping[str, Any], Sequence[str], None]


def _scenario_arg(scenario: ScenarioLike) -> Any:
    if isinstance(scenario, os.PathLike):
        return os.fspath(scenario)
    return scenario


class Run:
    """One simulated run: the columns of ``run.csv`` and the content of ``summary.json``.

    ``run[name]`` is a read-only 1-D ``numpy.ndarray`` (float64) per ``run.csv`` column,
    with the CLI's column names and exactly the values the CLI writes, bit for bit (the
    columns, units and meanings: ``amca run --help`` or the README's run.csv table, both
    from the one schema ``sim::RUN_COLUMNS``; flags as 0.0/1.0, an empty cell as NaN). ``run.columns`` lists the names in file order, ``run.summary`` is the summary
    dict, ``run.ok`` tells whether the run finished, ``run.error`` is the failure message
    of a diverged run (whose partial record is kept, as the CLI keeps it in run.csv).
    """

    __slots__ = ("_columns", "_data", "summary", "error", "_scenario")

    def __init__(
        self,
        columns: List[str],
        arrays: List[np.ndarray],
        summary: Dict[str, Any],
        error: Optional[str],
        scenario: str = "",
    ) -> None:
        self._columns = list(columns)
        self._data = dict(zip(columns, arrays))
        for a in arrays:
            a.flags.writeable = False
        #: The summary.json content (``status``, ``failure``, ``max_abs_error``, ...).
        self.summary: Dict[str, Any] = summary
        #: Why the run stopped early (None when it finished).
        self.error: Optional[str] = error
        self._scenario = scenario

    @property
    def columns(self) -> List[str]:
        """The ``run.csv`` column names, in file order."""
        return list(self._columns)

    @property
    def ok(self) -> bool:
        """Whether the run finished (``summary["status"] == "ok"``)."""
        return self.summary.get("status") == "ok"

    @property
    def verdict(self) -> Dict[str, Any]:
        """The task verdict (``summary["verdict"]``): ``pass`` (bool), ``failed`` (the failed
        criteria's names), ``warnings`` (a sentence each), ``checks`` (every criterion judged:
        ``criterion``, ``measured``, ``threshold``, ``holds``), ``settling_time`` and the
        ``criteria`` (the scenario's ``[verdict]`` thresholds)."""
        return self.summary.get("verdict") or {}

    @property
    def passed(self) -> bool:
        """Whether the task verdict passes (``verdict["pass"]``)."""
        return bool(self.verdict.get("pass", False))

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._data[name]
        except KeyError:
            raise KeyError(
                f"{name!r} is not a column of this run; columns: {', '.join(self._columns)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        """The number of recorded rows."""
        return len(self._data[self._columns[0]]) if self._columns else 0

    def to_dict(self) -> Dict[str, np.ndarray]:
        """The columns as a dict name -> array (the arrays are shared, not copied)."""
        return {c: self._data[c] for c in self._columns}

    def to_pandas(self) -> Any:
        """The run as a ``pandas.DataFrame`` with the ``run.csv`` columns (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Run.to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame(self.to_dict(), columns=self._columns)

    def to_mcap(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Write the run as the MCAP log ``amca run --mcap`` writes (docs/mcap.md): the same
        topics and values (no camera frames), the resolved scenario and the summary as
        metadata; atomically (the file appears only when complete). Raises OSError when it
        cannot be written."""
        if not self._scenario:
            raise ValueError("this Run has no resolved scenario (made by amca.run, it has one)")
        _amca.write_mcap(
            os.fspath(path),
            self._columns,
            [self._data[c] for c in self._columns],
            json.dumps(self.summary),
            self._scenario,
        )

    def __repr__(self) -> str:
        status = self.summary.get("status")
        failed = self.verdict.get("failed") or []
        verdict = "pass" if self.passed else "fail (" + ", ".join(failed) + ")"
        return (
            f"<amca.Run {status}, verdict {verdict}: "
            f"{len(self)} rows x {len(self._columns)} columns>"
        )


def run(scenario: ScenarioLike = None, overrides: Overrides = None) -> Run:
    """Simulate a scenario and return its record as numpy arrays.

    Parameters
    ----------
    scenario:
        A path to a scenario file (``str`` or ``os.PathLike``), scenario TOML text, a dict
        with the scenario file's layout (``{"gains": {"k_p": [8, 8]}, "seed": 3}``; values
        left out take the defaults), or None for the default scenario (the spec's
        reference task). A one-line string that names an existing file or ends in
        ``.toml`` is a path; any other string is TOML text.
    overrides:
        Values to change by TOML path, as ``amca run --set``: a dict such as
        ``{"gains.k_p[0]": 8, "controller.mode": "voltage", "task.target": [480, 450]}``
        (a ``str`` value is taken verbatim as the ``--set`` text, as on the command line;
        other values are written as TOML literals), or a list of ``"path=value"`` strings.

    Returns
    -------
    Run
        ``run["e1"]``, ``run.columns``, ``run.summary``, ``run.to_pandas()``. A run that
        diverges is not an exception: its partial record is returned, with
        ``summary["status"] == "failed"`` and the cause in ``summary["failure"]``.

    Raises
    ------
    ScenarioError
        The scenario cannot be read, is not valid TOML, has an unknown key, or has values
        out of range; the message names each invalid TOML path (``e.issues`` lists them).

    The simulation runs in Rust with the GIL released, so other Python threads keep
    running; it is deterministic for a scenario and seed.
    """
    columns, arrays, summary, error, resolved = _amca.run(_scenario_arg(scenario), overrides)
    return Run(columns, arrays, json.loads(summary), error, resolved)


def model(
    q: Sequence[float],
    qd: Sequence[float],
    v: Optional[Sequence[float]] = None,
    a: Optional[Sequence[float]] = None,
    scenario: ScenarioLike = None,
) -> Dict[str, np.ndarray]:
    """The arm's model at one state, as ``amca model --json`` prints it.

    Parameters
    ----------
    q, qd:
        Joint positions (rad) and velocities (rad/s), two numbers each.
    v, a:
        The ``v`` and ``a`` of the regressor ``Y(q, qd, v, a)``; default ``qd`` and 0.
    scenario:
        Take the robot (payload included) from this scenario (path, TOML text or dict)
        instead of the default arm.

    Returns
    -------
    dict
        numpy arrays under the keys of ``amca model --json``: ``q, qd, v, a`` (2,), ``H``
        inertia, ``C`` Coriolis, ``D`` friction, ``Hdot``, ``J`` arm Jacobian (2, 2), ``g``
        gravity torque (2,), ``theta`` base parameters (8,; 11, of spec 7, for an arm whose
        centres of mass lie off the link axes), ``Y`` regressor (2, 8 or 11) and
        ``Y_theta = Y @ theta = H a + C v + D v + g`` (2,).

    Raises
    ------
    ValueError
        ``q``, ``qd``, ``v`` or ``a`` is not two finite numbers (the message names it).
    ScenarioError
        The scenario cannot be loaded.
    """
    return _amca.model(q, qd, v, a, _scenario_arg(scenario))


class Checked(dict):  # type: ignore[type-arg]
    """A resolved scenario (a dict of the scenario file's layout) and its margins.

    It is the dict :func:`check` returns, equal to the plain dict, plus:

    * ``margins`` -- the discrete-time margins ``amca check`` prints (docs/tuning.md), a
      dict: ``rho_h``, ``rho_y``, ``rho_a``, ``rho_sigma``, ``rho_v`` (each ``value``, the
      worst over the task, ``at_tau``, ``at_q0``, ``safe``, ``limit``, ``is_safe``),
      ``feasibility``, ``path_volts``, ``kick_volts``, ``gravity_sag_px``, ``residual_px``,
      ``omega_s``, ``delay_frames``, ``warnings``; ``None`` for a law without them.
    * ``warnings`` -- the margins' warnings (``amca check``'s), or why there are no margins.
    """

    margins: Optional[Dict[str, Any]]
    warnings: List[str]

    def __init__(
        self, resolved: Dict[str, Any], margins: Optional[Dict[str, Any]], warnings: List[str]
    ) -> None:
        super().__init__(resolved)
        self.margins = margins
        self.warnings = warnings


class Tuned(dict):  # type: ignore[type-arg]
    """The tuned scenario (a dict of the scenario file's layout, ready for :func:`run`),
    with ``before`` and ``after``: the margins with the scenario's gains and with the
    tuned ones (as :attr:`Checked.margins`; every margin of ``after`` is safe), and
    ``gains``: the tuned ``[gains]`` section."""

    before: Dict[str, Any]
    after: Dict[str, Any]

    def __init__(
        self, tuned: Dict[str, Any], before: Dict[str, Any], after: Dict[str, Any]
    ) -> None:
        super().__init__(tuned)
        self.before = before
        self.after = after

    @property
    def gains(self) -> Dict[str, Any]:
        """The tuned ``[gains]`` section."""
        return dict(self["gains"])


def check(scenario: ScenarioLike = None, overrides: Overrides = None) -> Checked:
    """Validate a scenario and return it resolved, every default filled in (``amca check``).

    ``scenario`` and ``overrides`` are as for :func:`run`. The result is a dict with the
    scenario file's layout (``{"seed": 0, "controller": {...}, "gains": {...}, ...}``); it
    can be edited and passed back to :func:`run`. It also carries the margins ``amca
    check`` prints: ``check(...).margins["rho_v"]["value"]``, ``check(...).warnings``
    (:class:`Checked`).

    Raises
    ------
    ScenarioError
        As :func:`run`: the message names each invalid TOML path.
    """
    resolved, margins, why = _amca.check(_scenario_arg(scenario), overrides)
    if margins is None:
        return Checked(resolved, None, [f"no margins: {why}"])
    m = json.loads(margins)
    return Checked(resolved, m, list(m["warnings"]))


def tune(scenario: ScenarioLike = None, overrides: Overrides = None) -> Tuned:
    """Propose gains by the tuning rules of docs/tuning.md (``amca tune``).

    ``scenario`` and ``overrides`` are as for :func:`run`. Returns the scenario with the
    tuned gains (:class:`Tuned`, a dict to pass to :func:`run`), whose margins all meet
    their safe values.

    Raises
    ------
    ScenarioError
        The scenario cannot be loaded, or no gains meet every safe margin for its arm,
        amplifier, rates and task (the message names each unmet margin).
    """
    tuned, before, after = _amca.tune(_scenario_arg(scenario), overrides)
    return Tuned(tuned, json.loads(before), json.loads(after))


def identify(
    logs: Union[str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]],
    scenario: ScenarioLike = None,
    form: str = "torque",
    cutoff: float = 20.0,
    columns: Optional[Mapping[str, str]] = None,
    validate: Optional[Sequence[Union[str, "os.PathLike[str]"]]] = None,
    refine: str = "iv",
    horizon: float = 0.2,
    max_iterations: int = 20,
    friction: str = "viscous",
) -> Dict[str, Any]:
    """The arm's base parameters from logs (``amca identify``; spec 8).

    ``logs``: one or more CSV logs (run.csv, or any CSV with t, q1, q2, u1, u2 columns,
    named through ``columns={"t": "time", "q1": ...}``), stacked into one estimate.
    ``scenario`` gives the believed amplifier gains K̂_a (torque form; default the
    reference scenario's); ``form`` is ``"torque"`` (θ, 8 parameters) or ``"voltage"``
    (θ_v, 11); ``cutoff`` the zero-phase filter's, Hz; ``validate``: held-out logs;
    ``refine`` the refinement after least squares (``"iv"``: instrumental variables, the
    default; ``"oe"``: output error; ``"none"``), simulating over ``horizon`` s with at most
    ``max_iterations`` iterations (``amca identify --refine --horizon --max-iterations``);
    ``friction`` is ``"viscous"`` (θ7, θ8 only, the default) or ``"coulomb"`` (torque form:
    θ of 10, θ1…θ8 then Fc1, Fc2 of F_ci tanh(q̇_i/ε), the ``two-link-coulomb`` model's
    parameters; ``amca identify --friction``).

    Returns the dict ``amca identify --json`` prints: ``form``, ``friction``, ``parameters`` (name,
    unit, what, value, std), ``theta``, ``theta_std``, ``condition_number``,
    ``residual_rms``, ``inconsistencies``, ``theta_hat_end``, ``validation``, ``refine``,
    ``refinement`` (``method``, ``iterations``, ``theta_ls``, ...), ...

    Raises
    ------
    ValueError
        A log that cannot be used (the message names its file, row or column), or logs
        that do not determine θ (the message names the parameters).
    """
    paths = [logs] if isinstance(logs, (str, os.PathLike)) else list(logs)
    specs = [f"{k}={v}" for k, v in (columns or {}).items()]
    text = _amca.identify_logs(
        [os.fspath(p) for p in paths],
        _scenario_arg(scenario),
        form,
        float(cutoff),
        specs,
        [os.fspath(p) for p in (validate or [])],
        refine,
        float(horizon),
        int(max_iterations),
        friction,
    )
    return dict(json.loads(text))


def calibrate(
    logs: Union[str, "os.PathLike[str]", Sequence[Union[str, "os.PathLike[str]"]]],
    scenario: ScenarioLike = None,
    free_l2: bool = False,
    distortion: bool = False,
) -> Dict[str, Any]:
    """The camera from the frames of logs (``amca calibrate``; spec 8).

    ``logs``: CSVs with run.csv's t, q1, q2, y1, y2 and frame columns. ``scenario`` gives
    the link lengths, the principal point and the camera latency (default: the reference
    scenario); ``free_l2`` fits l2 too (l1 known); ``distortion`` one radial-distortion
    coefficient k1 (px⁻², r from the principal point in px; ``amca calibrate
    --distortion``). Returns the dict ``amca calibrate --json`` prints: ``alpha_lambda``
    (px/m), ``phi`` (rad), ``optical_center`` (m), ``offset`` (px), ``l2``, ``k1`` (None
    unless fitted), ``std``, ``residual_rms_px``, ``frames``.

    Raises
    ------
    ValueError
        A log that cannot be used, or frames that do not see the arm move.
    """
    paths = [logs] if isinstance(logs, (str, os.PathLike)) else list(logs)
    text = _amca.calibrate_logs(
        [os.fspath(p) for p in paths], _scenario_arg(scenario), free_l2, distortion
    )
    return dict(json.loads(text))


def excite(
    scenario: ScenarioLike = None,
    duration: float = 60.0,
    harmonics: int = 5,
    period: Optional[float] = None,
    candidates: int = 64,
    seed: int = 1,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    overrides: Overrides = None,
) -> Dict[str, Any]:
    """An exciting path for identification (``amca excite``; docs/identification.md).

    Designs ``[task] path = "fourier"`` of ``harmonics`` harmonics (fundamental period
    ``period`` s, default chosen from ``duration``), at rest at t = 0, that minimises the
    condition number of the stacked regressor along it within the sensor, half the
    joint-speed limit and 0.7 V_max (``candidates`` random starts from ``seed``).

    Returns the dict ``amca excite --json`` prints — ``condition_number``,
    ``scenario_condition_number`` (the scenario's own path over the same duration),
    ``omega``, ``duration``, ``peak_volts``, ``peak_speed``, ``fourier`` — and under
    ``"scenario"`` the text of the scenario that follows the path (written to ``out``
    when given; run it with :func:`run`).

    Raises
    ------
    ValueError
        A bad option (named) or no path within the limits.
    """
    text, scenario_text = _amca.excite(
        _scenario_arg(scenario),
        float(duration),
        int(harmonics),
        None if period is None else float(period),
        int(candidates),
        int(seed),
        None if out is None else os.fspath(out),
        overrides,
    )
    got = dict(json.loads(text))
    got["scenario"] = scenario_text
    return got


def from_urdf(
    urdf: Union[str, "os.PathLike[str]"],
    joints: Sequence[str],
    tip: Optional[str] = None,
    lock: Optional[Mapping[str, float]] = None,
    gravity: Optional[Sequence[float]] = None,
    base: ScenarioLike = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> Dict[str, Any]:
    """A scenario for two joints of a URDF arm (``amca scenario --from-urdf``; docs/urdf.md).

    ``joints`` are J1, J2 (J2 below J1); every other joint is locked at 0 or at its value
    in ``lock`` (``{"wrist_flex": 0.3}``); ``tip`` is the link the camera sees (default: the
    one deepest link below J2); ``gravity`` is in the URDF's root frame (default
    ``(0, 0, -9.81)``); camera, amplifier, gains and task come from ``base`` (default the
    reference scenario), the camera scaled to the arm's reach.

    Returns the dict ``amca scenario --from-urdf --json`` prints — ``model``, ``params``,
    ``q_sign``, ``q_offset`` (``q = q_sign * q_urdf + q_offset``), ``q_limits``, ``notes``,
    … — and under ``"scenario"`` the scenario's TOML text (written to ``out`` when given;
    pass it to :func:`tune`, :func:`check` or :func:`run`).

    Raises
    ------
    ValueError
        The URDF cannot be read, or its chain is no planar two-link arm (a prismatic joint,
        axes not parallel, gravity along the axes, no mass, no such joint …): every
        problem named.
    """
    if isinstance(joints, str) or len(joints) != 2:
        raise ValueError("joints: expected two joint names (J1, J2)")
    text, scenario_text = _amca.from_urdf(
        os.fspath(urdf),
        (str(joints[0]), str(joints[1])),
        tip,
        None if lock is None else [(str(k), float(v)) for k, v in dict(lock).items()],
        None if gravity is None else [float(g) for g in gravity],
        _scenario_arg(base),
        None if out is None else os.fspath(out),
    )
    got = dict(json.loads(text))
    got["scenario"] = scenario_text
    return got


def sweep(
    path: Union[str, "os.PathLike[str]"],
    jobs: Optional[int] = None,
    as_frame: Optional[bool] = None,
) -> Any:
    """Run a sweep file (``amca sweep``) in parallel; the rows of ``runs.csv``.

    Parameters
    ----------
    path:
        The sweep file (TOML; its ``scenario`` is read relative to it).
    jobs:
        Worker threads (None or 0 = all cores). The results do not depend on it.
    as_frame:
        True: return a ``pandas.DataFrame``; False: a list of dicts; None (default): a
        DataFrame when pandas is installed, else the list.

    Returns
    -------
    list of dict, or pandas.DataFrame
        One row per run, in run order, keyed by the ``runs.csv`` columns: ``run``, the
        variant and the varied values (one key per element of an array path:
        ``gains.k_p[0]``, ``gains.k_p[1]``), then ``status``, ``failure_cause`` (None when
        it finished), ``failure_time``, ``max_e1``, ..., ``claims_hold``, ``verdict``
        (``"pass"`` or ``"fail"``), ``verdict_failed`` (the failed criteria,
        ``;``-separated; None when it passes). Missing numbers are NaN, missing text None.
        A ``pandas.DataFrame`` with those columns when pandas is installed.

    Raises
    ------
    ScenarioError
        The sweep or its base scenario cannot be loaded.
    """
    rows = _amca.sweep(os.fspath(path), jobs)
    if as_frame is False:
        return rows
    try:
        import pandas as pd
    except ImportError:
        if as_frame:
            raise ImportError("sweep(as_frame=True) needs pandas: pip install pandas") from None
        return rows
    return pd.DataFrame(rows)
