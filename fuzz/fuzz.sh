#!/usr/bin/env bash
# Builds and runs rotorvib's fuzz targets without cargo-fuzz (docs/fuzzing.md).
#
#   fuzz/fuzz.sh build                 build every target (nightly, or stable with RUSTC_BOOTSTRAP=1)
#   fuzz/fuzz.sh run TARGET SECONDS    fuzz one target; new inputs go to fuzz/corpus/TARGET,
#                                      crashes to fuzz/artifacts/TARGET/
#   fuzz/fuzz.sh replay TARGET FILE... run the target on the given inputs once (a crash reproducer)
#
# The flags are those `cargo fuzz build` passes: libFuzzer's coverage instrumentation, compare
# tracing, AddressSanitizer, plus debug assertions and overflow checks (an overflow is a bug).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
triple="$(rustc -vV | sed -n 's/^host: //p')"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}"
toolchain="${FUZZ_TOOLCHAIN:-}"
if [ -z "$toolchain" ]; then
    if rustup run nightly rustc -V >/dev/null 2>&1; then toolchain=nightly; else toolchain=stable; export RUSTC_BOOTSTRAP=1; fi
fi
flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Zsanitizer=address \
-Cdebug-assertions -Coverflow-checks -Cforce-frame-pointers"
targets="scenario matrix_market op4_ascii op4_binary mat"
bin() { echo "$CARGO_TARGET_DIR/$triple/release/$1"; }
build() {
    RUSTFLAGS="$flags" cargo "+$toolchain" build --release --target "$triple" \
        $(for t in $targets; do printf -- '--bin %s ' "$t"; done)
}
case "${1:-}" in
build) build ;;
run)
    t="$2"; secs="$3"
    mkdir -p "corpus/$t" "artifacts/$t"
    "$(bin "$t")" -max_total_time="$secs" -timeout=10 -rss_limit_mb=4096 -max_len=65536 \
        -print_final_stats=1 -artifact_prefix="artifacts/$t/" "corpus/$t" "seeds/$t"
    ;;
replay)
    t="$2"; shift 2
    "$(bin "$t")" -runs=1 "$@"
    ;;
*) sed -n '2,9p' "$0"; exit 2 ;;
esac
