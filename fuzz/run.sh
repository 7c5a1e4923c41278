#!/usr/bin/env bash
# Builds the fuzz targets and runs each for SECONDS (default 30) on its seed corpus.
# Usage: fuzz/run.sh SECONDS [TARGET...]  (FUZZ_SEED: libFuzzer's seed, 1 by default,
# so that a run is reproducible; needs cargo-fuzz; stable Rust through
# RUSTC_BOOTSTRAP=1, which lets cargo-fuzz pass its -Z flags: checked on 1.95, where
# without it rustc refuses `-Z`). No sanitizer by default (FUZZ_SANITIZER=address
# for AddressSanitizer, which also works): the code is safe Rust, the findings are
# panics, overflows (checked in fuzz builds), located errors and the work limit, and
# without ASan the targets run about twice as fast.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
secs=${1:-30}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(track_csv scenario_toml mcap_track trajectory_csv tdm oem fit_small load)
export RUSTC_BOOTSTRAP=1
san=${FUZZ_SANITIZER:-none}
cargo fuzz build --sanitizer "$san" --release
for t in "${targets[@]}"; do
    mkdir -p corpus/$t artifacts/$t
    case $t in
        mcap_track|load) len=131072 ;;
        tdm|oem) len=65536 ;;
        *) len=8192 ;;
    esac
    # A fit may take its whole 10-s time limit and a little more.
    timeout=30
    [ "$t" = fit_small ] && timeout=20
    echo "== $t: $secs s"
    cargo fuzz run --sanitizer "$san" --release "$t" corpus/$t -- \
        -seed="${FUZZ_SEED:-1}" -max_total_time="$secs" -max_len=$len -timeout=$timeout -rss_limit_mb=4096 \
        -artifact_prefix=artifacts/$t/ -print_final_stats=1 2>&1 | \
        grep -E "^(stat::|#[0-9]+ +DONE|==|SUMMARY|.*panicked|Done)" || true
    if [ -n "$(find artifacts/$t -type f)" ]; then
        echo "FUZZ FINDING in $t:"; ls artifacts/$t
        exit 1
    fi
done
