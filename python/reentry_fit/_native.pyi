"""Type stubs of the native module ``reentry_fit._native`` (python/src/lib.rs).

Use the documented wrappers in ``reentry_fit`` instead: ``fit`` takes the
wrapper's keyword options as a dict and an in-memory track as a dict of lists;
``synth`` takes the command line's arguments as strings.
"""

from typing import Any, Dict, List, Optional, Tuple, TypedDict, Union

__version__: str

#: (column names, columns): one list of floats per column.
Table = Tuple[List[str], List[List[float]]]

class NativeFit(TypedDict):
    report_json: str
    trajectory: Table
    residuals: Table
    exit_code: int

def fit(track: Union[str, Dict[str, List[Any]]], datum: Optional[str], options: Dict[str, Any]) -> NativeFit:
    """Fits a track: a path, or columns (name -> list of floats, or of strings for
    ``time_utc``) with the ``datum`` of their positions; ``options`` are
    ``reentry_fit.fit``'s keyword options.

    Raises ValueError (bad input, the CLI's message), TypeError (an unknown
    option) or RuntimeError.
    """

def simulate(toml_text: str, path: str, step: Optional[float] = None) -> Table:
    """Flies a scenario given as TOML text; the trajectory's columns."""

def synth(argv: List[str]) -> int:
    """Makes a synthetic track: ``reentry-fit synth``'s arguments; returns 0."""

def json_to_toml(json: str) -> str:
    """A scenario given as JSON, as TOML text."""
