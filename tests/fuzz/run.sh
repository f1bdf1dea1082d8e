#!/usr/bin/env bash
# Runs every fuzz target of build-fuzz/ (.ci/setup --fuzz) for SECONDS each
# under ASan + UBSan: tests/fuzz/run.sh SECONDS [TARGET ...]. New inputs
# that reach new code go to build-fuzz/fuzz-corpus/TARGET (kept between
# runs, never committed); a finding (crash, sanitizer report, broken
# property, leak, an input slower than 30 s, an allocation over 256 MB)
# is saved as build-fuzz/fuzz-findings/TARGET-* and the script exits 1
# after running the rest. Replay one with build-fuzz/fuzz/fuzz_TARGET FILE,
# fix it, and keep it in tests/fuzz/regressions/TARGET/. COG_FUZZ_SEED
# fixes libFuzzer's random seed (CI: 1, so that a CI finding comes back
# the same way by hand); unset or 0, every run draws its own.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:?usage: tests/fuzz/run.sh SECONDS [TARGET ...]}
shift
build=${COG_FUZZ_BUILD:-build-fuzz}
if [ ! -f "$build/fuzz/targets.txt" ]; then
  echo "fuzz: no fuzz build in $build (run bash .ci/setup --fuzz)" >&2
  exit 2
fi
targets=("$@")
[ ${#targets[@]} -gt 0 ] || mapfile -t targets < "$build/fuzz/targets.txt"
mkdir -p "$build/fuzz-corpus" "$build/fuzz-findings" "$build/fuzz-tmp"
export COGMESH_PLUGIN_DIR=$PWD/$build
export TMPDIR=$PWD/$build/fuzz-tmp
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:allocator_may_return_null=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$PWD/.ci/lsan.supp:print_suppressions=0
failed=()
for t in "${targets[@]}"; do
  work=$build/fuzz-corpus/$t
  mkdir -p "$work"
  seeds=(tests/fuzz/corpus/$t)
  [ -d tests/fuzz/regressions/$t ] && seeds+=(tests/fuzz/regressions/$t)
  log=$build/fuzz-findings/$t.log
  # OpenImageIO leaks an error string when libpng jumps out of a corrupt
  # file; only full stacks (through a libstdc++ without frame pointers)
  # reach the suppression of .ci/lsan.supp.
  asan=$ASAN_OPTIONS
  case $t in read_png|read_jpeg|read_slices) asan=$asan:fast_unwind_on_malloc=0 ;; esac
  start=$(date +%s)
  if ASAN_OPTIONS=$asan "$build/fuzz/fuzz_$t" -seed="${COG_FUZZ_SEED:-0}" -max_total_time="$seconds" -timeout=30 \
       -rss_limit_mb=2560 -malloc_limit_mb=256 \
       -max_len=65536 -print_final_stats=1 -artifact_prefix="$build/fuzz-findings/$t-" \
       "$work" "${seeds[@]}" >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    echo "fuzz: $t: ${runs:-?} inputs in $(( $(date +%s) - start )) s, no finding"
  else
    echo "fuzz: $t: FINDING after $(( $(date +%s) - start )) s (log $log):"
    grep -E 'ERROR|fuzz:|SUMMARY|Test unit written' "$log" | head -8 | sed 's/^/    /'
    failed+=("$t")
  fi
done
n=${#targets[@]}
echo "fuzz: $(( n - ${#failed[@]} )) passed, ${#failed[@]} failed"
[ ${#failed[@]} -eq 0 ]
