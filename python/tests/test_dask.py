"""python/examples/dask_batch.py on a LocalCluster of 2 workers: the same summary
table and the same reports as `reentry-fit batch` for the same tracks."""

import importlib.util
import json
import shutil

import pytest

from conftest import FIXTURE, REPO

distributed = pytest.importorskip("distributed")


def _load_example():
    spec = importlib.util.spec_from_file_location("dask_batch", REPO / "python" / "examples" / "dask_batch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rows(path):
    rows = [json.loads(l) for l in path.read_text().splitlines()]
    for r in rows:
        r.pop("wall_s")
    return rows


def test_dask_batch_matches_the_cli_batch(cli, tmp_path):
    tracks = tmp_path / "tracks"
    tracks.mkdir()
    shutil.copy(FIXTURE, tracks / FIXTURE.name)
    shutil.copy(REPO / "fixtures" / "thesis-constant-1hz.csv", tracks / "thesis-constant-1hz.csv")
    (tracks / "bad.csv").write_text("t_s,lat_deg,lon_deg,alt_km\n0,25,-140,120\n1,25,-140,oops\n")

    cli_out, dask_out = tmp_path / "cli", tmp_path / "dask"
    p = cli("batch", tracks, "--out-dir", cli_out, "--max-maneuvers", "4")
    assert p.returncode == 2, p.stderr

    example = _load_example()
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        assert len(client.scheduler_info()["workers"]) == 2
        rows = example.run(tracks, dask_out, {"max_maneuvers": 4}, client)
    finally:
        client.close()
        cluster.close()
    assert len(rows) == 3

    assert _rows(dask_out / "summary.jsonl") == _rows(cli_out / "summary.jsonl")
    for name in ["thesis-marv-1hz", "thesis-constant-1hz"]:
        assert (dask_out / name / "report.json").read_text() == (cli_out / name / "report.json").read_text()
    # summary.csv: the same text but the wall-time column.
    def csv_rows(path):
        import csv
        with open(path) as f:
            table = list(csv.reader(f))
        i = table[0].index("wall_s")
        return [r[:i] + r[i + 1:] for r in table]
    assert csv_rows(dask_out / "summary.csv") == csv_rows(cli_out / "summary.csv")
