#!/usr/bin/env bash
# The fuzz stage of .ci/test: builds every cargo-fuzz target of tests/fuzz once and runs each
# from its seed corpus for FUZZ_SECONDS (default 20, at most 60). A crash (a panic included), a
# hang (10 s on one input) or memory above 2 GB fails the stage; the input that did it is kept
# in tests/fuzz/artifacts/TARGET/.
#
# FUZZ_SANITIZER (default `none`): `none` builds with the machine's own (stable) toolchain:
# libFuzzer's coverage instrumentation, overflow checks and debug assertions, no sanitizer
# (our crates have no `unsafe`; the build is several minutes faster and the targets run about
# twice as fast). `address` builds with AddressSanitizer and needs the nightly toolchain.
# The build goes to target/fuzz (FUZZ_TARGET_DIR). cargo-fuzz is installed when missing.
# Longer runs: README, Fuzzing.
set -euo pipefail
cd "$(dirname "$0")/../.."
root="$PWD"

FUZZ_SECONDS="${FUZZ_SECONDS:-20}"
case "$FUZZ_SECONDS" in
  '' | *[!0-9]*) echo "FUZZ_SECONDS must be a whole number of seconds, not '$FUZZ_SECONDS'" >&2; exit 2 ;;
esac
if [ "$FUZZ_SECONDS" -gt 60 ]; then FUZZ_SECONDS=60; fi
sanitizer="${FUZZ_SANITIZER:-none}"
target_dir="${FUZZ_TARGET_DIR:-$root/target/fuzz}"
toolchain=()
case "$sanitizer" in
  none) ;;
  address)
    if ! rustup toolchain list | grep -q '^nightly'; then
      echo "FUZZ_SANITIZER=address needs the nightly toolchain (rustup toolchain list shows none)" >&2
      exit 1
    fi
    toolchain=(+nightly)
    ;;
  *) echo "FUZZ_SANITIZER must be none or address, not '$sanitizer'" >&2; exit 2 ;;
esac

printf '\n=== %s ===\n' "fuzz (cargo-fuzz, sanitizer $sanitizer; $FUZZ_SECONDS s per target)"
if ! cargo fuzz --version > /dev/null 2>&1; then
  cargo install --locked cargo-fuzz --version 0.13.2
fi
cd tests/fuzz
# cargo-fuzz has no --locked; a tests/fuzz/Cargo.lock that lags behind a dependency added to
# the bridge or the core is brought up to date by cargo (said here, not a failure of the stage)
if ! cargo metadata --locked --format-version 1 > /dev/null 2>&1; then
  echo "note: tests/fuzz/Cargo.lock is out of date (cargo metadata --manifest-path" \
    "tests/fuzz/Cargo.toml > /dev/null adds what is missing; commit it); cargo does so for this run" >&2
fi
build=(-s "$sanitizer" --target-dir "$target_dir")
t0=$SECONDS
cargo "${toolchain[@]}" fuzz build "${build[@]}"
echo "--- fuzz build: $((SECONDS - t0)) s"
for t in $(cargo fuzz list); do
  work="$target_dir/corpus/$t"
  mkdir -p "$work"
  log="$target_dir/$t.log"
  echo "--- fuzz $t (${FUZZ_SECONDS} s)"
  status=0
  cargo "${toolchain[@]}" fuzz run "${build[@]}" "$t" "$work" "corpus/$t" -- \
    -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 -max_len=1024 \
    -print_final_stats=1 > "$log" 2>&1 || status=$?
  grep -E "^(#[0-9]+.*DONE|stat::number_of_executed_units|stat::peak_rss_mb)" "$log" || true
  if [ "$status" -ne 0 ]; then
    tail -60 "$log"
    echo "fuzz target $t failed (exit $status); the input is in tests/fuzz/artifacts/$t/" >&2
    exit 1
  fi
done
