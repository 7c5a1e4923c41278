"""reentry_fit: fit tracks of atmospheric re-entry vehicles from Python.

The same fit as the ``reentry-fit`` command line (the same Rust library, the same
options, the same checks and messages)::

    import reentry_fit
    r = reentry_fit.fit("fixtures/thesis-marv-1hz.csv", max_maneuvers=4)
    r.report["segments"]      # the JSON report of ``reentry-fit fit --json``, as a dict
    r.maneuvers               # the detected maneuvers (dicts of the report)
    r.residuals               # DataFrame (or dict of numpy arrays without pandas)

Options
-------
Every keyword option is the command line's option of the same name, ``_`` for
``-``, with a Python value: ``sigma_km=0.05`` is ``--sigma-km 0.05``;
``predict_impact=True``; ``switch=[400, 800]``; ``fix={"cd": 1.3}``;
``site=(28, -134, 0)``; ``density_correction=False`` (or ``"off"``);
``atmosphere="us76"``; ``bank="free"`` (``"auto"``, the default, fits the bank
only when the zero-bank fit misfits; ``"zero"`` never). They are read into the library's own options (no command
line in between): an unknown keyword raises ``TypeError``, as a Python function's
would.

Errors
------
Bad input (a file, a value, an option) raises ``ValueError`` with the message the
CLI prints after ``reentry-fit: error:`` (a bad file names its line, an in-memory
track its row). A failure for another reason raises ``RuntimeError``. A fit that
does not converge returns its result, flagged (``converged`` is False), as the CLI
writes its report and exits 3.

The GIL is released while a flight is simulated or a track fitted, so threads (or a
Dask cluster's workers with several threads) fit tracks in parallel.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native

__all__ = ["fit", "simulate", "synth", "FitResult", "SynthResult", "__version__"]

__version__: str = _native.__version__

try:  # pandas is optional: tables are DataFrames when it is present.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

#: read_csv's option that reads every float back to the bit (pandas 3's default).
_ROUND_TRIP: Dict[str, str] = (
    {"float_precision": "round_trip"} if _pd is not None and int(_pd.__version__.split(".")[0]) < 3 else {}
)

Table = Any  # a pandas DataFrame, or a dict of column name -> numpy array

#: Columns a position track may carry (docs/formats.md, "Track CSV").
POSITION_COLUMNS = ("t_s", "lat_deg", "lon_deg", "alt_km")


def _value(v: Any) -> str:
    """One option value as the command line's text (floats round-trip)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float, np.number)) for x in v):
        return ",".join(_value(x) for x in v)  # e.g. site=(lat, lon, alt)
    return str(v)


def _argv(**options: Any) -> List[str]:
    """The command-line arguments that :func:`synth`'s keyword ``options`` stand for
    (``reentry-fit synth`` writes files, and takes its arguments as text; :func:`fit`
    reads its keywords into the library's options, with no command line).

    >>> _argv(sigma_km=0.05, radar=[(28, -134, 0)], t_end=600.0)
    ['--sigma-km', '0.05', '--radar', '28,-134,0', '--t-end', '600.0']
    """
    out: List[str] = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            out.append(flag)
        elif isinstance(value, Mapping):
            for k, v in value.items():
                out += [flag, f"{k}={_value(v)}"]
        elif isinstance(value, (list, tuple)) and not (
            key in ("site", "radar") and value and not isinstance(value[0], (list, tuple, str))
        ):
            for v in value:
                out += [flag, _value(v)]
        else:
            out += [flag, _value(value)]
    return out


def _table(names_columns: Tuple[List[str], List[List[float]]]) -> Table:
    names, columns = names_columns
    data = {n: np.asarray(c, dtype=float) for n, c in zip(names, columns)}
    if "edited" in data:
        data["edited"] = data["edited"].astype(np.int64)
    if _pd is not None:
        return _pd.DataFrame(data, columns=names)
    return data


class FitResult:
    """The result of :func:`fit`.

    Attributes
    ----------
    report : dict
        The JSON report of ``reentry-fit fit --json`` (docs/formats.md, "Fit report
        JSON"), every field, as ``json.loads`` gives it. For an in-memory track its
        ``track_file`` is ``"<memory>"``.
    trajectory : DataFrame or dict of numpy arrays
        The fitted flight on the 1-s grid of ``fit.csv`` (its columns: t_s, v_km_s,
        gamma_rad, psi_deg, alt_km, ..., mach).
    residuals : DataFrame or dict of numpy arrays
        The residuals of ``residuals.csv``: t_s, observed - model north/east/up (km),
        the normalized residuals, ``edited`` (1 for an outlier left out).
    maneuvers : list of dict
        ``report["maneuvers"]``: switch time ``t_s``, its curvature ``sigma_s`` and
        its profile-likelihood ``interval_95_s`` and ``interval_68_s`` (``[lo, hi]``,
        possibly asymmetric; ``profile`` says how they were found), L/D and
        ballistic coefficient before and after, the test that accepted it.
    converged : bool
        Whether the fit converged (the CLI's exit code 0; else 3).
    exit_code : int
        The CLI's exit code for this fit (0 or 3).
    """

    def __init__(self, native: Dict[str, Any]):
        self.report: Dict[str, Any] = json.loads(native["report_json"])
        self.trajectory: Table = _table(native["trajectory"])
        self.residuals: Table = _table(native["residuals"])
        self.exit_code: int = int(native["exit_code"])

    @property
    def converged(self) -> bool:
        """Whether the final least squares converged."""
        return bool(self.report["converged"])

    @property
    def maneuvers(self) -> List[Dict[str, Any]]:
        """The detected maneuvers, by time (the report's ``maneuvers``)."""
        return self.report["maneuvers"]

    @property
    def segments(self) -> List[Dict[str, Any]]:
        """The fitted segments (the report's ``segments``)."""
        return self.report["segments"]

    def __repr__(self) -> str:
        times = ", ".join(
            f"{m['t_s']:.1f}±{m['sigma_s']:.2f}" if m.get("sigma_s") is not None else f"{m['t_s']:.1f}"
            for m in self.maneuvers
        )
        chi2 = self.report["fit"].get("chi2_reduced")
        chi2_text = f"{chi2:.3f}" if isinstance(chi2, (int, float)) and math.isfinite(chi2) else "n/a"
        return (
            f"<reentry_fit.FitResult {self.report['track_file']!r}: "
            f"{'converged' if self.converged else 'NOT converged'}, "
            f"{len(self.maneuvers)} maneuver(s) [{times}] s, chi2/dof {chi2_text}, "
            f"{len(self.segments)} segment(s)>"
        )


def _columns(track: Any) -> Dict[str, list]:
    """An in-memory track (DataFrame or mapping of arrays) as columns for the
    library's column reader: floats, or strings for ``time_utc``."""
    if _pd is not None and isinstance(track, _pd.DataFrame):
        items = [(str(c), track[c].to_numpy()) for c in track.columns]
    elif isinstance(track, Mapping):
        items = [(str(k), np.asarray(v)) for k, v in track.items()]
    else:
        raise TypeError(
            "track: expected a path (str or os.PathLike), a pandas DataFrame or a dict of arrays, "
            f"got {type(track).__name__}"
        )
    out: Dict[str, list] = {}
    for name, values in items:
        if values.dtype.kind in "fiub":
            out[name] = values.astype(float).tolist()
        elif values.dtype.kind == "M":
            # datetime64 (a parsed time_utc column): ISO-8601 UTC text, to the ns.
            out[name] = [s + "Z" for s in np.datetime_as_string(values.astype("datetime64[ns]"), unit="ns")]
        elif values.dtype == object and len(values) and hasattr(values[0], "isoformat"):
            # Timestamps or datetimes: UTC when they say nothing.
            out[name] = [_iso_utc(x) for x in values]
        else:
            out[name] = [str(x) for x in values.tolist()]
    return out


def _iso_utc(t: Any) -> str:
    """A datetime or Timestamp as ISO-8601 UTC text (naive times are UTC)."""
    if getattr(t, "tzinfo", None) is not None:
        import datetime as _dt

        t = t.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return t.isoformat() + "Z"


def fit(track: Union[str, "os.PathLike[str]", Any], *, datum: Optional[str] = None, **options: Any) -> FitResult:
    """Fits a track: the initial state, L/D and CD of every segment, the switch
    times; detects the maneuvers. ``reentry-fit fit TRACK [OPTIONS]``.

    Parameters
    ----------
    track
        A track file (CSV, MCAP, CCSDS TDM/OEM: read by its content, whatever its
        name), or an in-memory track: a pandas DataFrame or a dict of numpy arrays
        with the columns of a track CSV: ``t_s`` (or ``time_utc``) and ``lat_deg,
        lon_deg, alt_km`` (optional ``sigma_km`` or ``sigma_h_km, sigma_v_km``), or
        the radar columns ``range_km, az_deg, el_deg`` [``range_rate_km_s``], their
        ``sigma_*`` and ``site_*`` columns. An in-memory track is read by the same
        reader as a file (every check, every message; rows counted from 1).
    datum
        For an in-memory track only: the datum of its positions, ``"sphere"`` or
        ``"wgs84"`` (default: a DataFrame's ``attrs["datum"]``, which :func:`synth`
        sets; else none, read as WGS-84 like a file without its ``# datum:`` line).
        For a file, the option ``geodetic=`` overrides the file's line.
    **options
        The CLI's fit options (see the module's doc), e.g. ``sigma_km=0.05,
        max_maneuvers=4, atmosphere="us76", predict_impact=True,
        json="report.json", out_dir="fit-out"``.

    Returns
    -------
    FitResult

    Raises
    ------
    ValueError
        Bad input: the CLI's message (a bad file names its line, an in-memory
        track its row; a bad option value names the option).
    TypeError
        An unknown keyword, or a track of another type.
    RuntimeError
        A failure for another reason.
    """
    if isinstance(track, (str, os.PathLike)):
        if datum is not None:
            raise ValueError("datum= is for an in-memory track; give geodetic='sphere' or 'wgs84' for a file")
        return FitResult(_native.fit(os.fspath(track), None, options))
    if datum is None:
        datum = getattr(track, "attrs", {}).get("datum") if hasattr(track, "attrs") else None
    return FitResult(_native.fit(_columns(track), datum, options))


def _scenario_text(scenario: Union[str, "os.PathLike[str]", Mapping[str, Any]]) -> Tuple[str, str]:
    """(TOML text, path naming it) of a scenario given as a path, TOML text or dict."""
    if isinstance(scenario, Mapping):
        return _native.json_to_toml(json.dumps(scenario)), "<dict>"
    if isinstance(scenario, os.PathLike) or (
        isinstance(scenario, str) and "\n" not in scenario and "=" not in scenario
    ):
        path = os.fspath(scenario)
        try:
            with open(path, encoding="utf-8") as f:
                return f.read(), path
        except OSError as e:
            raise ValueError(f"{path}: cannot read the scenario: {e.strerror}") from None
    if isinstance(scenario, str):
        return scenario, "<string>"
    raise TypeError(f"scenario: expected a path, TOML text or a dict, got {type(scenario).__name__}")


def simulate(scenario: Union[str, "os.PathLike[str]", Mapping[str, Any]], *, step: Optional[float] = None) -> Table:
    """Flies a scenario (``reentry-fit simulate SCENARIO.toml``).

    Parameters
    ----------
    scenario
        A scenario file (TOML), TOML text, or a dict of the same tables
        (docs/formats.md, "Scenario").
    step
        Output step (s); default the scenario's ``output.step_s``, else 1.

    Returns
    -------
    The trajectory: a DataFrame (or a dict of numpy arrays without pandas) with the
    columns of ``simulate``'s CSV (t_s, v_km_s, gamma_rad, psi_deg, alt_km, ...).

    Raises
    ------
    ValueError
        A bad scenario: the CLI's message, naming the key (and line).
    """
    text, path = _scenario_text(scenario)
    return _table(_native.simulate(text, path, step))


class SynthResult:
    """The result of :func:`synth`: the track written and its truth.

    Attributes
    ----------
    path : pathlib.Path or None
        The track file (``out=``), or None when it was written to a temporary folder.
    track : DataFrame or dict of numpy arrays
        The track's columns (a DataFrame's ``attrs["datum"]`` is the file's
        ``# datum:`` line, so ``fit(result.track)`` reads it like the file).
    datum : str or None
        The file's ``# datum:`` line.
    truth : dict
        The ``.truth.json`` beside the track: the true switch times, segments, state.
    """

    def __init__(self, path: Path, keep: bool):
        self.path: Optional[Path] = path if keep else None
        with open(path.with_suffix(".truth.json"), encoding="utf-8") as f:
            self.truth: Dict[str, Any] = json.load(f)
        self.datum: Optional[str] = None
        comments = []
        with open(path, encoding="utf-8") as f:
            for line in f:
                if not line.startswith("#"):
                    break
                comments.append(line[1:].strip())
                if line[1:].strip().startswith("datum:"):
                    self.datum = line.split(":", 1)[1].strip()
        self.comments: List[str] = comments
        self.track: Table = _read_track_csv(path, self.datum)

    def __repr__(self) -> str:
        n = len(self.track["t_s"]) if "t_s" in self.track else len(next(iter(self.track.values())))
        where = str(self.path) if self.path else "(temporary)"
        return f"<reentry_fit.SynthResult {where}: {n} points, datum {self.datum}>"


def _read_track_csv(path: Path, datum: Optional[str]) -> Table:
    if _pd is not None:
        df = _pd.read_csv(path, comment="#", **_ROUND_TRIP)
        df.attrs["datum"] = datum
        return df
    import csv

    with open(path, encoding="utf-8") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, body = rows[0], rows[1:]
    out: Dict[str, Any] = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        try:
            out[name] = np.array([float(x) if x else math.nan for x in col])
        except ValueError:
            out[name] = np.array(col)
    return out


def synth(
    scenario: Union[str, "os.PathLike[str]", Mapping[str, Any]],
    *,
    dt: float,
    seed: int,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    **options: Any,
) -> SynthResult:
    """Samples a simulated flight and adds Gaussian noise: a synthetic track
    (``reentry-fit synth SCENARIO --dt S --seed N --out TRACK.csv [OPTIONS]``).

    Parameters
    ----------
    scenario
        A scenario file, TOML text or a dict (see :func:`simulate`).
    dt, seed
        The sampling interval (s) and the seed of the noise (``--dt``, ``--seed``).
    out
        The track file to write (its truth goes beside it, ``.truth.json``); default
        a temporary folder, removed once the track is read back.
    **options
        The CLI's synth options: ``sigma_km=0.05``, ``t_start=``, ``t_end=``,
        ``radar=[(lat, lon, alt), ...]``, ``sigma_range_km=``, ``epoch=``, ...

    Returns
    -------
    SynthResult
    """
    text, name = _scenario_text(scenario)
    with tempfile.TemporaryDirectory(prefix="reentry-fit-") as tmp:
        if name.startswith("<"):
            scenario_path = Path(tmp) / "scenario.toml"
            scenario_path.write_text(text, encoding="utf-8")
        else:
            scenario_path = Path(name)
        keep = out is not None
        track_path = Path(out) if keep else Path(tmp) / "track.csv"
        if "radar" in options and options["radar"] and isinstance(options["radar"][0], (int, float)):
            options["radar"] = [options["radar"]]
        args = [str(scenario_path), "--dt", _value(dt), "--seed", _value(seed), "--out", str(track_path)]
        _native.synth(args + _argv(**options))
        return SynthResult(track_path, keep)
