#!/usr/bin/env bash
# Runs every cargo-fuzz target of tests/fuzz from its seed corpus for FUZZ_SECONDS (default 30,
# at most 60 here; longer runs: cargo +nightly fuzz run TARGET directly). A crash, a hang (10 s
# on one input) or memory above 2 GB fails the run. Needs the nightly toolchain; installs
# cargo-fuzz when it is missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
stage() { printf '\n=== %s ===\n' "$*"; }

stage "fuzz (cargo-fuzz, nightly; ${FUZZ_SECONDS:-30} s per target)"
# Each target of tests/fuzz runs from its seed corpus for FUZZ_SECONDS (at most 60); a crash,
# a hang (10 s on one input) or memory above 2 GB fails the suite. Longer runs: README, Fuzzing.
FUZZ_SECONDS="${FUZZ_SECONDS:-30}"
if [ "$FUZZ_SECONDS" -gt 60 ]; then FUZZ_SECONDS=60; fi
if ! rustup toolchain list | grep '^nightly' > /dev/null; then
  echo "the fuzz stage needs the nightly toolchain (rustup toolchain list shows none)" >&2
  exit 1
fi
if ! cargo fuzz --version > /dev/null 2>&1; then
  cargo install --locked cargo-fuzz
fi
(
  cd tests/fuzz
  cargo +nightly fuzz build
  for t in $(cargo +nightly fuzz list); do
    work="target/ci-corpus/$t"
    mkdir -p "$work"
    echo "--- fuzz $t (${FUZZ_SECONDS} s)"
    status=0
    cargo +nightly fuzz run "$t" "$work" "corpus/$t" -- \
      -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 -max_len=1024 \
      -print_final_stats=1 > "$work.log" 2>&1 || status=$?
    grep -E "^(#[0-9]+.*DONE|stat::number_of_executed_units|stat::peak_rss_mb)" "$work.log" || true
    if [ "$status" -ne 0 ]; then
      tail -40 "$work.log"
      echo "fuzz target $t failed (exit $status); the input is in tests/fuzz/artifacts/$t" >&2
      exit 1
    fi
  done
)

