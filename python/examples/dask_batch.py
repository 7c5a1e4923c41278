#!/usr/bin/env python3
"""Fit a directory of tracks on a Dask ``distributed`` cluster; write the same
summary table as ``reentry-fit batch`` (summary.csv and summary.jsonl: the same
columns, the same values but the wall time) and each track's report.json.

    python dask_batch.py TRACKS_DIR --out-dir OUT [--scheduler tcp://HOST:8786] \
        [--workers 2] [--options '{"max_maneuvers": 4, "atmosphere": "us76"}']

Without ``--scheduler`` it starts a LocalCluster of ``--workers`` processes (one
thread each: a fit is one thread, and the GIL is released while it runs). Every
worker needs ``reentry_fit`` installed (``pip install ./python``) and the track
files at the same paths (a shared file system), as ``batch`` does on one machine.
The fit options are ``reentry_fit.fit``'s keyword options as a JSON object
(``--options '{"max_maneuvers": 4}'``), read into the library's options on the
workers.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Sequence

#: summary.csv's columns, in batch's order (src/batch.rs, SUMMARY_COLUMNS).
COLUMNS = [
    "file",
    "name",
    "sha256",
    "status",
    "exit_code",
    "converged",
    "maneuvers",
    "maneuver_t_s",
    "maneuver_sigma_s",
    "maneuver_lo95_s",
    "maneuver_hi95_s",
    "lift_to_drag",
    "ballistic_coefficient_kg_m2",
    "chi2_reduced",
    "wall_s",
    "resumed",
    "error",
]

TRACK_SUFFIXES = {".csv", ".mcap", ".tdm", ".oem"}


def find_tracks(directory: Path) -> List[Path]:
    """The track files under ``directory``, in batch's order (sorted paths)."""
    found = [
        p
        for p in directory.rglob("*")
        if p.is_file() and p.suffix.lower() in TRACK_SUFFIXES and not p.name.startswith(".")
    ]
    return sorted(found, key=lambda p: str(p))


def names(paths: Sequence[Path]) -> List[str]:
    """Each track's folder name, as batch gives it (the stem; STEM-HASH8 when two
    share a stem)."""
    stems = [p.stem for p in paths]
    out = []
    for p, s in zip(paths, stems):
        if stems.count(s) > 1:
            out.append(f"{s}-{hashlib.sha256(str(p).encode()).hexdigest()[:8]}")
        else:
            out.append(s)
    return out


def fit_one(path: str, name: str, options: Dict[str, Any]) -> Dict[str, Any]:
    """Fits one track on a worker: its summary row and its report's JSON text."""
    from reentry_fit import _native

    start = time.perf_counter()
    try:
        with open(path, "rb") as f:
            sha = hashlib.sha256(f.read()).hexdigest()
    except OSError:
        sha = ""
    row: Dict[str, Any] = {"file": path, "name": name, "sha256": sha, "resumed": False}
    try:
        native = _native.fit(path, None, dict(options))
        report = json.loads(native["report_json"])
        row.update(
            status="converged" if report["converged"] else "not_converged",
            exit_code=native["exit_code"],
            converged=report["converged"],
            maneuvers=len(report["maneuvers"]),
            maneuver_t_s=[m["t_s"] for m in report["maneuvers"]],
            maneuver_sigma_s=[m["sigma_s"] for m in report["maneuvers"]],
            maneuver_lo95_s=[(m["interval_95_s"] or [None, None])[0] for m in report["maneuvers"]],
            maneuver_hi95_s=[(m["interval_95_s"] or [None, None])[1] for m in report["maneuvers"]],
            lift_to_drag=[s["lift_to_drag"] for s in report["segments"]],
            ballistic_coefficient_kg_m2=[s["ballistic_coefficient_kg_m2"] for s in report["segments"]],
            chi2_reduced=report["fit"]["chi2_reduced"],
            error=None,
        )
        report_json = native["report_json"]
    except (ValueError, TypeError, RuntimeError) as e:
        row.update(
            status="bad_input" if isinstance(e, ValueError) else "failed",
            exit_code=2 if isinstance(e, ValueError) else 1,
            converged=False,
            maneuvers=None,
            maneuver_t_s=[],
            maneuver_sigma_s=[],
            maneuver_lo95_s=[],
            maneuver_hi95_s=[],
            lift_to_drag=[],
            ballistic_coefficient_kg_m2=[],
            chi2_reduced=None,
            error=str(e),
        )
        report_json = None
    row["wall_s"] = time.perf_counter() - start
    return {"row": {k: row[k] for k in COLUMNS}, "report_json": report_json}


def _num(x: float) -> str:
    """A number as batch writes it: the shortest text that reads back the same
    (Rust's ryu and Python's repr agree on the digits; ryu writes 1e-5, repr 1e-05)."""
    r = repr(float(x))
    if "e" in r:
        mant, exp = r.split("e")
        r = f"{mant}e{int(exp)}"
    return r


def csv_fields(row: Dict[str, Any]) -> List[str]:
    """The row as summary.csv's text fields (lists joined by ';')."""
    lst = lambda v: ";".join("" if x is None else _num(x) for x in v)  # noqa: E731
    return [
        row["file"],
        row["name"],
        row["sha256"],
        row["status"],
        str(row["exit_code"]),
        "true" if row["converged"] else "false",
        "" if row["maneuvers"] is None else str(row["maneuvers"]),
        lst(row["maneuver_t_s"]),
        lst(row["maneuver_sigma_s"]),
        lst(row["maneuver_lo95_s"]),
        lst(row["maneuver_hi95_s"]),
        lst(row["lift_to_drag"]),
        lst(row["ballistic_coefficient_kg_m2"]),
        "" if row["chi2_reduced"] is None else _num(row["chi2_reduced"]),
        _num(row["wall_s"]),
        "true" if row["resumed"] else "false",
        row["error"] or "",
    ]


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_summary(out_dir: Path, rows: List[Dict[str, Any]]) -> None:
    """summary.csv and summary.jsonl, as batch writes them."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(csv_fields(r))
    _write_atomically(out_dir / "summary.csv", buf.getvalue())
    _write_atomically(
        out_dir / "summary.jsonl",
        "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in rows),
    )


def run(tracks_dir: Path, out_dir: Path, options: Dict[str, Any], client: Any) -> List[Dict[str, Any]]:
    """Fits every track under ``tracks_dir`` on ``client``'s cluster into ``out_dir``;
    the summary rows in batch's order."""
    paths = find_tracks(tracks_dir)
    if not paths:
        raise SystemExit(f"dask_batch: {tracks_dir}: no track file")
    futures = [
        client.submit(fit_one, str(p), n, options, pure=False) for p, n in zip(paths, names(paths))
    ]
    results = client.gather(futures)
    out_dir.mkdir(parents=True, exist_ok=True)
    for res in results:
        d = out_dir / res["row"]["name"]
        d.mkdir(exist_ok=True)
        if res["report_json"] is not None:
            _write_atomically(d / "report.json", res["report_json"])
    rows = [r["row"] for r in results]
    write_summary(out_dir, rows)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("tracks", type=Path, help="directory of track files")
    p.add_argument("--out-dir", type=Path, required=True)
    p.add_argument("--scheduler", help="address of a running scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers (without --scheduler)")
    p.add_argument("--options", default="{}", help="reentry_fit.fit's keyword options as a JSON object")
    a = p.parse_args(argv)
    fit_options = json.loads(a.options)

    from dask.distributed import Client, LocalCluster

    start = time.perf_counter()
    if a.scheduler:
        client = Client(a.scheduler)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True)
        client = Client(cluster)
    try:
        rows = run(a.tracks, a.out_dir, fit_options, client)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - start
    failed = sum(r["exit_code"] in (1, 2) for r in rows)
    print(
        f"{len(rows)} tracks in {wall:.1f} s ({wall / len(rows):.2f} s per track), "
        f"{sum(r['converged'] for r in rows)} converged, {failed} failed; "
        f"summary in {a.out_dir / 'summary.csv'}"
    )
    codes = [r["exit_code"] for r in rows]
    return 1 if 1 in codes else 2 if 2 in codes else 3 if 3 in codes else 0


if __name__ == "__main__":
    sys.exit(main())
