"""Type stubs of the native module ``reentry_fit._native`` (python/src/lib.rs).

Use the documented wrappers in ``reentry_fit`` instead: these take the command
line's arguments as strings.
"""

from typing import List, Optional, Tuple, TypedDict

__version__: str

#: (column names, columns): one list of floats per column.
Table = Tuple[List[str], List[List[float]]]

class NativeFit(TypedDict):
    report_json: str
    trajectory: Table
    residuals: Table
    exit_code: int

def fit(argv: List[str]) -> NativeFit:
    """Fits a track: ``argv`` is ``reentry-fit fit``'s arguments (the track first).

    Raises ValueError (bad input, the CLI's message) or RuntimeError.
    """

def simulate(toml_text: str, path: str, step: Optional[float] = None) -> Table:
    """Flies a scenario given as TOML text; the trajectory's columns."""

def synth(argv: List[str]) -> int:
    """Makes a synthetic track: ``reentry-fit synth``'s arguments; returns 0."""

def json_to_toml(json: str) -> str:
    """A scenario given as JSON, as TOML text."""
