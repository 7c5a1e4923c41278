"""Type stubs of ``reentry_fit`` (the implementation, with its docstrings, is
``__init__.py``)."""

import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Union

__version__: str

Table = Any  # pandas.DataFrame, or Dict[str, numpy.ndarray] without pandas
PathLike = Union[str, "os.PathLike[str]"]
Scenario = Union[str, "os.PathLike[str]", Mapping[str, Any]]

POSITION_COLUMNS: tuple

class FitResult:
    report: Dict[str, Any]
    trajectory: Table
    residuals: Table
    exit_code: int
    @property
    def converged(self) -> bool: ...
    @property
    def maneuvers(self) -> List[Dict[str, Any]]: ...
    @property
    def segments(self) -> List[Dict[str, Any]]: ...

class SynthResult:
    path: Optional[Path]
    track: Table
    datum: Optional[str]
    truth: Dict[str, Any]
    comments: List[str]

def fit(track: Union[PathLike, Any], *, datum: Optional[str] = None, **options: Any) -> FitResult: ...
def simulate(scenario: Scenario, *, step: Optional[float] = None) -> Table: ...
def synth(
    scenario: Scenario,
    *,
    dt: float,
    seed: int,
    out: Optional[PathLike] = None,
    **options: Any,
) -> SynthResult: ...
