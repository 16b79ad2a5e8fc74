#!/usr/bin/env bash
# Fuzzes every input format pdhuman reads, each target for a bounded time (not part of the test
# suite). Uses cargo fuzz (libFuzzer, coverage-guided, nightly) when it is installed, else the
# libFuzzer-free replay/mutation harness in fuzz/src/bin/replay.rs on the stable toolchain.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default 60 s, all targets)
#   FUZZ_ENGINE=replay scripts/fuzz.sh 30 npy bvh        (force the stable harness)
#
# Targets: npy npz pickle torch recipe bvh amass environment wheel body. Seeds are fuzz/seeds/T/
# (committed, made by fuzz/make_seeds.py); inputs found along the way go to fuzz/corpus/T/, crashes
# to fuzz/artifacts/T/. Every crash becomes a regression test in the owning crate (docs/ROBUSTNESS.md).
# Exit status: 0 when no target crashed, 1 otherwise.
set -euo pipefail

cd "$(dirname "$0")/../fuzz"
seconds="${1:-60}"
shift || true
all_targets=(npy npz pickle torch recipe bvh amass environment wheel body)
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=("${all_targets[@]}")

engine="${FUZZ_ENGINE:-}"
if [[ -z "$engine" ]]; then
    if cargo +nightly fuzz --version >/dev/null 2>&1; then engine=libfuzzer; else engine=replay; fi
fi
echo "fuzz.sh: engine $engine, ${seconds} s per target: ${targets[*]}"

failed=()
if [[ "$engine" == libfuzzer ]]; then
    cargo +nightly fuzz build -O
    for target in "${targets[@]}"; do
        mkdir -p "corpus/$target" "artifacts/$target"
        # 4 GiB: a legitimate 16k environment map decodes to 1.6 GB; anything past that is a bug.
        # -timeout: one input running 10 s is a hang worth reporting.
        if ! cargo +nightly fuzz run -O "$target" "corpus/$target" "seeds/$target" -- \
            -max_total_time="$seconds" -rss_limit_mb=4096 -timeout=10 -print_final_stats=1 \
            2>"artifacts/$target/last-run.log"; then
            failed+=("$target")
            tail -n 30 "artifacts/$target/last-run.log"
        fi
        grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "artifacts/$target/last-run.log" \
            | tr '\n' ' ' | sed "s/^/$target: /"
        echo
    done
else
    cargo build --release --no-default-features --bin fuzz-replay
    if ! ./target/release/fuzz-replay --seconds "$seconds" "${targets[@]}"; then
        failed+=("see above")
    fi
fi

if [[ ${#failed[@]} -gt 0 ]]; then
    echo "fuzz.sh: crashes in: ${failed[*]} (inputs in fuzz/artifacts/)"
    exit 1
fi
echo "fuzz.sh: no crashes"
