"""reentry_fit.fit against the CLI: the same report for a file, a DataFrame and a
dict of arrays; the CLI's messages as ValueError; the result object."""

import json
import threading

import numpy as np
import pandas as pd
import pytest

import reentry_fit
from conftest import FIXTURE


@pytest.fixture(scope="module")
def cli_report(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "report.json"
    cli(FIXTURE, "--json", out, check=0)
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def from_file():
    return reentry_fit.fit(str(FIXTURE))


def test_the_fixtures_report_is_the_clis_json(cli_report, from_file):
    # The report is deterministic (no wall time, no date): every field is equal,
    # the track_file too (the same path string).
    assert from_file.report == cli_report
    assert from_file.converged and from_file.exit_code == 0
    assert [round(m["t_s"]) for m in from_file.maneuvers] == [400, 800, 1200]


def test_every_maneuver_carries_its_profile_intervals(from_file):
    for m in from_file.maneuvers:
        lo95, hi95 = m["interval_95_s"]
        lo68, hi68 = m["interval_68_s"]
        assert lo95 < lo68 < m["t_s"] < hi68 < hi95
        # Strong maneuvers: the profile is the curvature's within 30 %.
        half = 0.5 * (hi95 - lo95)
        assert abs(half / (1.96 * m["sigma_s"]) - 1.0) < 0.3
        assert m["profile"]["limited_by"] == ["profile", "profile"]


def test_the_result_object(from_file):
    traj, res = from_file.trajectory, from_file.residuals
    assert isinstance(traj, pd.DataFrame) and isinstance(res, pd.DataFrame)
    assert list(traj.columns[:5]) == ["t_s", "v_km_s", "gamma_rad", "psi_deg", "alt_km"]
    assert np.all(np.diff(traj["t_s"]) > 0) and traj["t_s"].iloc[0] == 0.0
    assert list(res.columns) == ["t_s", "north_km", "east_km", "up_km", "north_norm", "east_norm", "up_norm", "edited"]
    assert len(res) == from_file.report["fit"]["points"]
    # Normalized residuals of a converged fit with true sigmas: about unit spread.
    assert 0.8 < float(np.std(res["north_norm"])) < 1.2
    text = repr(from_file)
    assert "converged" in text and "3 maneuver(s)" in text and "400.1" in text


def _without_source(report):
    """The report without what names the source: the track file, and the datum
    note's reason (a file's `# datum:` line, or the columns' datum=)."""
    r = dict(report)
    r.pop("track_file")
    r["notes"] = [n.split(" (")[0] if n.startswith("Datum:") else n for n in r["notes"]]
    return r


def test_a_dataframe_and_arrays_give_the_files_result(from_file):
    df = pd.read_csv(FIXTURE, comment="#", **reentry_fit._ROUND_TRIP)
    by_df = reentry_fit.fit(df, datum="sphere")
    assert by_df.report["track_file"] == "<memory>"
    assert _without_source(by_df.report) == _without_source(from_file.report)
    arrays = {c: df[c].to_numpy() for c in df.columns}
    by_arrays = reentry_fit.fit(arrays, datum="sphere")
    assert _without_source(by_arrays.report) == _without_source(from_file.report)
    pd.testing.assert_frame_equal(by_arrays.residuals, from_file.residuals)
    # Without the datum the track is read as WGS-84, as a file without the line is.
    wgs = reentry_fit.fit(arrays.copy(), max_maneuvers=0)
    assert any("Datum: wgs84" in n for n in wgs.report["notes"])


def test_options_map_to_the_command_line(cli, tmp_path):
    from reentry_fit import _native

    # The keywords are exactly the CLI's fit options (`_` for `-`).
    help_text = cli("fit", "--help", check=0).stdout
    import re

    flags = {f[2:].replace("-", "_") for f in re.findall(r"--[a-z][a-z0-9-]+", help_text)}
    flags -= {"help", "verbose"}
    assert set(_native.fit_keywords()) == flags, (set(_native.fit_keywords()) ^ flags)
    out = tmp_path / "cli.json"
    cli(FIXTURE, "--json", out, "--max-maneuvers", "2", "--switch", "400", "--atmosphere", "us76", check=3)
    r = reentry_fit.fit(FIXTURE, max_maneuvers=2, switch=[400], atmosphere="us76", json=tmp_path / "py.json")
    assert r.report == json.loads(out.read_text())
    assert (tmp_path / "py.json").read_text() == out.read_text()
    assert r.exit_code == 3 and not r.converged


def _cli_message(cli, *args):
    p = cli(*args)
    assert p.returncode == 2, p.stderr
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("reentry-fit: error: ")
    return line[len("reentry-fit: error: "):]


def test_bad_input_raises_value_error_with_the_clis_message(cli, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,lat_deg,lon_deg,alt_km\n0,25,-140,120\n1,25,-140,oops\n")
    with pytest.raises(ValueError) as e:
        reentry_fit.fit(bad)
    assert str(e.value) == _cli_message(cli, bad)
    assert "bad.csv:3" in str(e.value)

    with pytest.raises(ValueError) as e:
        reentry_fit.fit(FIXTURE, atmosphere="martian")
    assert str(e.value) == _cli_message(cli, FIXTURE, "--atmosphere", "martian")

    with pytest.raises(ValueError) as e:
        reentry_fit.fit(FIXTURE, mass_per_area=-3.0)
    assert str(e.value) == _cli_message(cli, FIXTURE, "--mass-per-area", "-3.0")

    # An unknown keyword is a TypeError, as a Python function's; a value of the
    # wrong type a ValueError naming the keyword.
    with pytest.raises(TypeError, match="no_such_option"):
        reentry_fit.fit(FIXTURE, no_such_option=1)
    with pytest.raises(ValueError, match="max_maneuvers"):
        reentry_fit.fit(FIXTURE, max_maneuvers="many")

    # An in-memory track gets the file's checks, and the message names its row:
    # times must increase.
    df = pd.DataFrame({"t_s": [0.0, 2.0, 1.0], "lat_deg": [25.0] * 3, "lon_deg": [-140.0] * 3, "alt_km": [120.0] * 3})
    with pytest.raises(ValueError, match=r"<memory>: row 3: column `t_s`"):
        reentry_fit.fit(df)
    bad_value = df.assign(t_s=[0.0, 1.0, 2.0], alt_km=[120.0, float("nan"), 119.0])
    with pytest.raises(ValueError, match=r"row 2: column `alt_km`: NaN is not finite"):
        reentry_fit.fit(bad_value)
    with pytest.raises(TypeError):
        reentry_fit.fit(42)


def test_the_gil_is_released_while_a_fit_runs(from_file):
    # While a fit runs in another thread, this thread keeps running Python: with
    # the GIL held through the fit, its loop would stop for the whole fit.
    import time
    from reentry_fit import _native

    result = {}
    t = threading.Thread(target=lambda: result.setdefault("native", _native.fit(str(FIXTURE), None, {})))
    start = last = time.perf_counter()
    longest_pause = 0.0
    t.start()
    while t.is_alive():
        now = time.perf_counter()
        longest_pause = max(longest_pause, now - last)
        last = now
    elapsed = time.perf_counter() - start
    t.join()
    assert json.loads(result["native"]["report_json"]) == from_file.report
    assert elapsed > 0.1, elapsed
    assert longest_pause < elapsed / 4, (longest_pause, elapsed)


def test_radar_columns_in_memory_give_the_files_result(tmp_path):
    from conftest import SCENARIO

    s = reentry_fit.synth(SCENARIO, dt=2.0, seed=3, t_end=600.0, radar=[(28, -134, 0), (33, -127, 0)], out=tmp_path / "radar.csv")
    assert {"range_km", "az_deg", "el_deg", "site_lat_deg"} <= set(s.track.columns)
    by_file = reentry_fit.fit(s.path)
    arrays = {c: s.track[c].to_numpy() for c in s.track.columns}
    by_arrays = reentry_fit.fit(arrays, datum=s.datum)
    assert by_file.converged
    assert _without_source(by_arrays.report) == _without_source(by_file.report)
    assert "range_norm" in by_arrays.residuals.columns


def test_the_mach_correction_through_python_is_the_clis(cli, tmp_path):
    out = tmp_path / "cli.json"
    cli(FIXTURE, "--json", out, "--mach-correction", "on", check=0)
    r = reentry_fit.fit(FIXTURE, mach_correction="on")
    assert r.report == json.loads(out.read_text())
    aero = r.report["aerodynamics"]
    assert aero["mach_correction"] and aero["profile"]
    # Every segment's flown L/D within 1 % of the fixture's truth.
    truth = [0.8 / 1.3, 0.336 / 0.244, 0.655 / 0.892, 0.8 / 1.3]
    for seg, ld in zip(r.report["segments"], truth):
        assert abs(seg["flown_lift_to_drag"] / ld - 1) < 0.01


def test_the_bank_through_python_is_the_clis(cli, tmp_path):
    out = tmp_path / "cli.json"
    cli(FIXTURE, "--json", out, "--bank", "free", check=0)
    r = reentry_fit.fit(FIXTURE, bank="free")
    assert r.report == json.loads(out.read_text())
    assert r.report["bank"] == "free"
    # The fixture flies at zero bank: every segment's fitted bank within 0.1 deg.
    for seg in r.report["segments"]:
        assert abs(seg["bank_deg"]) < 0.1 and seg["sigma"]["bank_deg"] > 0
    assert [m["kind"] for m in r.report["maneuvers"]] == ["lift_change"] * 3


def test_the_roll_rate_through_python_is_the_clis(cli, tmp_path):
    # The Shuttle-like fixture's reversals flown as rolls at a known 10 deg/s
    # (they are steps: the fit misfits, and says so the same way).
    shuttle = FIXTURE.parent / "bank" / "shuttle-like-1hz.csv"
    out = tmp_path / "cli.json"
    p = cli(shuttle, "--json", out, "--roll-rate", "10")
    r = reentry_fit.fit(shuttle, roll_rate=10)
    assert r.report == json.loads(out.read_text())
    assert r.exit_code == p.returncode
    rate = r.report["roll_rate"]
    assert rate["free"] is False and abs(rate["deg_s"] - 10) < 1e-9
    assert reentry_fit.fit(shuttle, roll_rate="step").report["roll_rate"] is None
    with pytest.raises(ValueError, match="roll_rate"):
        reentry_fit.fit(shuttle, roll_rate=-3)


def test_the_climatology_through_python_is_the_clis(cli, tmp_path):
    # A dated track over NRLMSISE-00 (docs/model.md, "Climatology base air"): the
    # same report as the command line's, its base air and prior named; an undated
    # one refused with the command line's message.
    from conftest import SCENARIO

    s = reentry_fit.synth(SCENARIO, dt=2.0, seed=3, t_end=600.0, sigma_km=0.05, epoch="2025-04-15T09:00:00Z", out=tmp_path / "dated.csv")
    out = tmp_path / "cli.json"
    cli(s.path, "--json", out, "--atmosphere", "nrlmsise00", check=0)
    r = reentry_fit.fit(s.path, atmosphere="nrlmsise00")
    assert r.report == json.loads(out.read_text())
    air = r.report["atmosphere"]
    assert air["base_model"].startswith("table NRLMSISE-00 along the track from 2025-04-15T09:00:00")
    assert air["prior"]["sigma_ln"] == 0.2
    with pytest.raises(ValueError) as e:
        reentry_fit.fit(FIXTURE, atmosphere="nrlmsise00")
    assert str(e.value) == _cli_message(cli, FIXTURE, "--atmosphere", "nrlmsise00")
