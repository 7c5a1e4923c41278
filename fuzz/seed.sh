#!/usr/bin/env bash
# Seed corpora of the fuzz targets from the fixtures (fixtures/, data/scenarios/,
# fixtures/ccsds/) and from small files the built binary writes (an MCAP log, a
# radar track, a TDM, an OEM, a trajectory). Usage: fuzz/seed.sh PATH/TO/reentry-fit
# Inputs are cut short (libFuzzer's -max_len): the first rows of each fixture.
set -euo pipefail
bin=${1:?usage: fuzz/seed.sh PATH/TO/reentry-fit}
cd "$(dirname "${BASH_SOURCE[0]}")"
root=..
c=corpus
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p $c/track_csv $c/scenario_toml $c/mcap_track $c/trajectory_csv $c/tdm $c/oem $c/fit_small $c/load
# Track CSVs: the fixtures' first rows, as they are and as synth writes a radar track.
for f in $root/fixtures/*.csv; do
    head -40 "$f" > "$c/track_csv/$(basename "$f")"
    head -34 "$f" > "$c/fit_small/$(basename "$f")"
done
"$bin" synth $root/data/scenarios/thesis-marv-as-published.toml --dt 1 --seed 3 --t-end 40 \
    --out "$tmp/radar.csv" --radar 28,-134,0 --radar 33,-127,0 --sigma-range-rate-km-s 0.001 \
    --epoch 2026-12-13T11:15:38.250Z --tdm "$tmp/radar.tdm" --oem "$tmp/truth.oem" 2>/dev/null
head -30 "$tmp/radar.csv" > $c/track_csv/radar.csv
head -c 60000 "$tmp/radar.tdm" > $c/tdm/radar.tdm
"$bin" synth $root/data/scenarios/thesis-marv-as-published.toml --dt 1 --seed 4 --t-end 40 \
    --out "$tmp/radar2.csv" --radar 28,-134,0 --epoch 2026-12-13T11:15:38.250Z \
    --tdm "$tmp/radar.xml" --oem "$tmp/truth.xml" 2>/dev/null
head -c 60000 "$tmp/radar.xml" > $c/tdm/radar.xml
head -c 60000 "$tmp/truth.oem" > $c/oem/truth.oem
head -c 60000 "$tmp/truth.xml" > $c/oem/truth.xml
# Scenarios.
cp $root/data/scenarios/*.toml $c/scenario_toml/
# A trajectory for plot: the first rows of a simulation.
"$bin" simulate $root/data/scenarios/thesis-marv.toml --step 10 --out "$tmp/traj.csv" 2>/dev/null
head -30 "$tmp/traj.csv" > $c/trajectory_csv/thesis-marv.csv
# An MCAP log: the fit of 25 points (its track, trajectory, residuals, report).
head -28 $root/fixtures/thesis-constant-1hz.csv > "$tmp/short.csv"
"$bin" "$tmp/short.csv" --log $c/mcap_track/fit.mcap >/dev/null 2>&1 || true
# `load` reads any of them, by content.
for t in track_csv mcap_track tdm oem; do
    cp $c/$t/* $c/load/ 2>/dev/null || true
done
# Inputs that once found a bug, kept as regressions (tests/hostile.rs reads them too).
for d in regressions/*/; do
    t=$(basename "$d")
    cp "$d"* "$c/$t/"
done
echo "seeded $(find $c -type f | wc -l) files in fuzz/$c"
