"""simulate -> synth -> fit: the planted switch times are recovered within their
sigmas; a scenario given as a path, TOML text or dict flies the same flight."""

import tomllib

import numpy as np
import pytest

import reentry_fit
from conftest import SCENARIO


def test_a_scenario_as_path_text_or_dict_flies_the_same():
    by_path = reentry_fit.simulate(SCENARIO)
    text = SCENARIO.read_text()
    by_text = reentry_fit.simulate(text)
    by_dict = reentry_fit.simulate(tomllib.loads(text))
    assert by_path.equals(by_text) and by_path.equals(by_dict)
    # The thesis-marv flight reaches the ground after its three maneuvers.
    assert by_path["t_s"].iloc[-1] > 1200 and by_path["alt_km"].iloc[-1] < 1e-6
    cl = by_path["cl"].to_numpy()
    assert sorted(set(np.round(cl, 3))) == [0.336, 0.655, 0.8]
    coarse = reentry_fit.simulate(SCENARIO, step=10.0)
    assert np.allclose(np.diff(coarse["t_s"].to_numpy()[:-1]), 10.0)


def test_a_bad_scenario_raises_value_error():
    with pytest.raises(ValueError, match=r"<dict>:3:1: missing field `v_km_s`"):
        reentry_fit.simulate({"name": "x", "initial": {"t_s": 0.0}})
    with pytest.raises(ValueError, match="step"):
        reentry_fit.simulate(SCENARIO, step=-1.0)


def test_simulate_synth_fit_recovers_the_switch_times(tmp_path):
    s = reentry_fit.synth(SCENARIO, dt=1.0, seed=11, sigma_km=0.05, t_end=1000.0, out=tmp_path / "t.csv")
    truth_switches = [t for t in s.truth["switch_times_s"] if t < 1000.0]
    assert truth_switches == [400.0, 800.0]
    assert s.path == tmp_path / "t.csv" and s.datum == "sphere"
    assert s.track["t_s"].iloc[-1] <= 1000.0
    r = reentry_fit.fit(s.path)
    assert r.converged
    found = [m["t_s"] for m in r.maneuvers]
    assert len(found) == len(truth_switches), r
    for m, t in zip(r.maneuvers, truth_switches):
        assert abs(m["t_s"] - t) < 4 * m["sigma_s"] + 0.05, (m["t_s"], m["sigma_s"], t)
    # The track in memory (its DataFrame carries the file's datum) fits the same.
    again = reentry_fit.fit(s.track)
    assert [m["t_s"] for m in again.maneuvers] == found
    # Without out=, the track lives in memory only.
    mem = reentry_fit.synth(SCENARIO, dt=5.0, seed=1, sigma_km=0.05, t_end=300.0)
    assert mem.path is None and len(mem.track) == 61
    with pytest.raises(ValueError, match="--dt"):
        reentry_fit.synth(SCENARIO, dt=-1.0, seed=1, sigma_km=0.05)
