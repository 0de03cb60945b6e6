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
    ) -> None: ...
    @property
    def columns(self) -> List[str]: ...
    @property
    def ok(self) -> bool: ...
    def __getitem__(self, name: str) -> FloatArray: ...
    def __contains__(self, name: object) -> bool: ...
    def __iter__(self) -> Iterator[str]: ...
    def __len__(self) -> int: ...
    def to_dict(self) -> Dict[str, FloatArray]: ...
    def to_pandas(self) -> Any: ...

def run(scenario: ScenarioLike = None, overrides: Overrides = None) -> Run: ...
def check(scenario: ScenarioLike = None, overrides: Overrides = None) -> Dict[str, Any]: ...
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
