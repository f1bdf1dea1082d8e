#!/usr/bin/env bash
# Long fuzz runs: bash bench/fuzz.sh SECONDS [TARGET ...] builds the fuzz
# targets (.ci/setup --fuzz: clang, libFuzzer, ASan + UBSan) and runs each
# for SECONDS, its corpus growing in build-fuzz/fuzz-corpus/ from run to
# run. CI runs the same targets for 20 s each (.ci/test).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:?usage: bash bench/fuzz.sh SECONDS [TARGET ...]}
shift
bash .ci/setup --fuzz
bash tests/fuzz/run.sh "$seconds" "$@"
