"""Type stubs of the ``amca`` package (see the docstrings in ``__init__.py``)."""

import os
from typing import Any, Dict, Iterator, List, Literal, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

ScenarioLike = Union[str, os.PathLike[str], Mapping[str, Any], None]
Overrides = Union[Mapping[str, Any], Sequence[str], None]
FloatArray = npt.NDArray[np.float64]
Vec2 = Union[Sequence[float], FloatArray]

DEFAULT_SCENARIO_TOML: str
__version__: str

class ScenarioError(ValueError):
    """Bad scenario input; the message names each invalid TOML path."""

    issues: List[Tuple[str, str]]

class Run:
    """One simulated run: run.csv columns as numpy arrays and summary.json as a dict."""

    summary: Dict[str, Any]
    error: Optional[str]
    def __init__(
        self,
        columns: List[str],
        arrays: List[FloatArray],
        summary: Dict[str, Any],
        error: Optional[str],
        scenario: str = ...,
    ) -> None: ...
    @property
    def columns(self) -> List[str]: ...
    @property
    def ok(self) -> bool: ...
    @property
    def verdict(self) -> Dict[str, Any]: ...
    @property
    def passed(self) -> bool: ...
    def __getitem__(self, name: str) -> FloatArray: ...
    def __contains__(self, name: object) -> bool: ...
    def __iter__(self) -> Iterator[str]: ...
    def __len__(self) -> int: ...
    def to_dict(self) -> Dict[str, FloatArray]: ...
    def to_pandas(self) -> Any: ...
    def to_mcap(self, path: Union[str, "os.PathLike[str]"]) -> None: ...

def run(scenario: ScenarioLike = None, overrides: Overrides = None) -> Run: ...
class Checked(Dict[str, Any]):
    margins: Optional[Dict[str, Any]]
    warnings: List[str]
    def __init__(
        self, resolved: Dict[str, Any], margins: Optional[Dict[str, Any]], warnings: List[str]
    ) -> None: ...

class Tuned(Dict[str, Any]):
    before: Dict[str, Any]
    after: Dict[str, Any]
    def __init__(
        self, tuned: Dict[str, Any], before: Dict[str, Any], after: Dict[str, Any]
    ) -> None: ...
    @property
    def gains(self) -> Dict[str, Any]: ...

def check(scenario: ScenarioLike = None, overrides: Overrides = None) -> Checked: ...
def tune(scenario: ScenarioLike = None, overrides: Overrides = None) -> Tuned: ...
def calibrate(
    logs: Union[str, os.PathLike[str], Sequence[Union[str, os.PathLike[str]]]],
    scenario: ScenarioLike = None,
    free_l2: bool = False,
    distortion: bool = False,
) -> Dict[str, Any]: ...
def excite(
    scenario: ScenarioLike = None,
    duration: float = 60.0,
    harmonics: int = 5,
    period: Optional[float] = None,
    candidates: int = 64,
    seed: int = 1,
    out: Optional[Union[str, os.PathLike[str]]] = None,
    overrides: Overrides = None,
) -> Dict[str, Any]: ...
def from_urdf(
    urdf: Union[str, os.PathLike[str]],
    joints: Sequence[str],
    tip: Optional[str] = None,
    lock: Optional[Mapping[str, float]] = None,
    gravity: Optional[Sequence[float]] = None,
    base: ScenarioLike = None,
    out: Optional[Union[str, os.PathLike[str]]] = None,
) -> Dict[str, Any]: ...
def identify(
    logs: Union[str, os.PathLike[str], Sequence[Union[str, os.PathLike[str]]]],
    scenario: ScenarioLike = None,
    form: str = "torque",
    cutoff: float = 20.0,
    columns: Optional[Mapping[str, str]] = None,
    validate: Optional[Sequence[Union[str, os.PathLike[str]]]] = None,
    refine: str = "iv",
    horizon: float = 0.2,
    max_iterations: int = 20,
    friction: str = "viscous",
) -> Dict[str, Any]: ...
def model(
    q: Vec2,
    qd: Vec2,
    v: Optional[Vec2] = None,
    a: Optional[Vec2] = None,
    scenario: ScenarioLike = None,
) -> Dict[str, FloatArray]: ...
@overload
def sweep(
    path: Union[str, os.PathLike[str]], jobs: Optional[int] = None, as_frame: Literal[False] = ...
) -> List[Dict[str, Any]]: ...
@overload
def sweep(
    path: Union[str, os.PathLike[str]], jobs: Optional[int] = None, as_frame: Optional[bool] = None
) -> Any: ...

class Step:
    """One Controller.step: the command and every signal of the law."""

    @property
    def t(self) -> float: ...
    @property
    def volts(self) -> FloatArray: ...
    @property
    def volts_unsaturated(self) -> FloatArray: ...
    @property
    def saturated(self) -> Tuple[bool, bool]: ...
    @property
    def y_d(self) -> FloatArray: ...
    @property
    def y_dot_d(self) -> FloatArray: ...
    @property
    def y_ddot_d(self) -> FloatArray: ...
    @property
    def theta_hat(self) -> FloatArray: ...
    @property
    def signals(self) -> Dict[str, FloatArray]: ...
    def keys(self) -> List[str]: ...
    def __contains__(self, name: str) -> bool: ...
    def __getitem__(self, name: str) -> FloatArray: ...

class Controller:
    """The scenario's law, state and desired path, one measurement at a time."""

    def __init__(self, scenario: ScenarioLike = None, overrides: Overrides = None) -> None: ...
    def step(self, t: float, q: Vec2, qd: Vec2, y: Vec2, frame_time: float) -> Step: ...
    def reset(self) -> None: ...
    @property
    def theta_hat(self) -> FloatArray: ...
    @property
    def state(self) -> Dict[str, Any]: ...
    @property
    def period(self) -> float: ...

class Plant:
    """The scenario's true arm, amplifiers, disturbances and camera."""

    def __init__(self, scenario: ScenarioLike = None, overrides: Overrides = None) -> None: ...
    def integrate(
        self, q: Vec2, qd: Vec2, volts: Vec2, t0: float, h: Optional[float] = None
    ) -> Tuple[FloatArray, FloatArray]: ...
    def camera(self, q: Vec2) -> FloatArray: ...
    @property
    def q0(self) -> FloatArray: ...
    @property
    def qd0(self) -> FloatArray: ...
    @property
    def period(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def frame_rate(self) -> float: ...
    @property
    def theta(self) -> FloatArray: ...
