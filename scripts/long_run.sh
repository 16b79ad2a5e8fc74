#!/usr/bin/env bash
# The long-run memory check (not part of the test suite): `generate` of 5,000 training samples at
# 64x64 (records and images) with the process's resident memory (VmRSS from /proc/PID/status)
# sampled every 0.5 s. Resident memory must not grow after the first few hundred samples: the
# check compares the peak after sample WARMUP with the resident size when WARMUP samples were done.
#
#   scripts/long_run.sh [OUT_DIR] [COUNT] [WARMUP]     (defaults: a temporary dir, 5000, 500)
#
# PDHUMAN_BIN=path uses an already built binary instead of building the release one.
# Writes OUT_DIR/rss.csv (seconds, samples done, VmRSS KiB) and prints the curve every 500 samples.
# Exit status: 0 when growth after warm-up stays within max(16 MiB, 5 %), 1 otherwise.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$(mktemp -d)}"
count="${2:-5000}"
warmup="${3:-500}"
dataset="$out/dataset"
mkdir -p "$out"
rm -rf "$dataset"

# PDHUMAN_BIN: an already built binary; otherwise the release build.
pdhuman="${PDHUMAN_BIN:-}"
if [[ -z "$pdhuman" ]]; then
    cargo build --release --bin pdhuman --manifest-path "$root/Cargo.toml" >&2
    target_dir="$(cargo metadata --format-version 1 --no-deps --manifest-path "$root/Cargo.toml" \
        | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')"
    pdhuman="$target_dir/release/pdhuman"
fi

# ci-tiny's settings at 64x64 (its recipe has no relative paths, so it can live anywhere).
recipe="$out/long-run.toml"
sed -e 's/^width = .*/width = 64/' -e 's/^height = .*/height = 64/' -e 's/^name = .*/name = "long-run"/' \
    "$root/manifests/ci-tiny.toml" >"$recipe"

"$pdhuman" generate --recipe "$recipe" --out "$dataset" --split train --count "$count" --quiet &
pid=$!
csv="$out/rss.csv"
echo "seconds,samples,vmrss_kib" >"$csv"
start=$EPOCHREALTIME
while kill -0 "$pid" 2>/dev/null; do
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
    done_samples=$({ wc -l <"$dataset/samples/train.jsonl"; } 2>/dev/null || echo 0)
    if [[ -n "$rss" ]]; then
        awk -v now="$EPOCHREALTIME" -v start="$start" -v n="$done_samples" -v rss="$rss" \
            'BEGIN { printf "%.1f,%d,%d\n", now - start, n, rss }' >>"$csv"
    fi
    sleep 0.5
done
wait "$pid"

echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo), $(uname -sr)"
echo "command: $pdhuman generate --recipe $recipe --out $dataset --split train --count $count"
awk -F, -v warmup="$warmup" -v count="$count" '
    NR == 1 { next }
    { t = $1; n = $2; rss = $3; if (rss > peak) peak = rss }
    n >= warmup && base == "" { base = rss }
    n >= warmup && rss > after { after = rss }
    n >= next_mark { printf "  %5d samples  %7.1f s  VmRSS %7.1f MiB\n", n, t, rss / 1024; next_mark += 500 }
    END {
        printf "  %5d samples  %7.1f s  VmRSS %7.1f MiB (last sample)\n", n, t, rss / 1024
        if (base == "") { print "too few samples to judge growth"; exit 1 }
        growth = after - base
        limit = base * 0.05; if (limit < 16384) limit = 16384
        printf "VmRSS at %d samples: %.1f MiB; peak after: %.1f MiB; growth %.1f MiB (limit %.1f MiB); overall peak %.1f MiB\n",
            warmup, base / 1024, after / 1024, growth / 1024, limit / 1024, peak / 1024
        if (growth > limit) { print "FAIL: resident memory grows after warm-up"; exit 1 }
        print "OK: resident memory is flat after warm-up"
    }' "$csv"
