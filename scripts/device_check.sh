#!/usr/bin/env bash
# The GPU check of issue 18, item 4: `pdhuman bench` and `pdhuman check` on a Vulkan GPU, with the
# adapter named, prepared so that the machine with the GPU needs no Rust toolchain, no network and
# under 10 minutes.
#
#   bash scripts/device_check.sh prepare
#       On a machine with the toolchain and `.ci/setup` done (x86-64 Linux, like the GPU machine):
#       builds the release binary and strips it into .device/bin (about 15 MB), copies the open
#       body and the environment maps from the cache into .device/cache, and downloads the
#       Vulkan loader's Debian package into .device/debs. About 20 MB in all; .device/ is ignored
#       by git, so take it along with the checkout.
#
#   bash scripts/device_check.sh run OUT_DIR [--allow-cpu]
#       On the GPU machine, in the checkout's root: installs the loader if none is there, points it
#       at NVIDIA's driver where the container runtime mounts it outside the loader's search path,
#       refuses a CPU adapter (lavapipe) unless --allow-cpu is given (for trying the script on a
#       machine without a GPU), then writes into OUT_DIR:
#         machine.txt   cores, GPUs (nvidia-smi -L), the adapter pdhuman opened
#         bench.txt     `pdhuman bench --count COUNT --frames 600`: end to end, per stage, CPU per
#                       sample, the renderer alone
#         check.txt     `pdhuman check` of a dataset of COUNT training and COUNT test samples
#         summary.txt   the lines to quote: adapter, samples/s end to end, the render thread's bound,
#                       frames/s, check verdict
#       COUNT is $PDHUMAN_DEVICE_COUNT, default 2000; the run takes about 3 minutes on an H100
#       with 16 cores if the GPU path holds the rates the CPU-bound stages allow.
set -euo pipefail
cd "$(dirname "$0")/.."

here=.device
bin="$here/bin/pdhuman"

prepare() {
    local cache="${PDHUMAN_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/pdhuman}"
    cargo build --release --bin pdhuman
    rm -rf "$here"
    mkdir -p "$here/bin" "$here/cache" "$here/debs"
    strip -o "$bin" "${CARGO_TARGET_DIR:-target}/release/pdhuman"
    # The open body: built into the cache if it is not there yet.
    XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}" "$bin" body build-open
    local bodies=("$cache"/open_body_v*.npz)
    if [ ! -f "${bodies[0]}" ]; then
        echo "device_check: no open body in $cache after 'pdhuman body build-open'" >&2
        exit 1
    fi
    cp "${bodies[@]}" "$here/cache/"
    if [ ! -d "$cache/environments" ]; then
        echo "device_check: $cache/environments is missing; run 'bash .ci/setup' (or 'pdhuman assets fetch') first" >&2
        exit 1
    fi
    cp -r "$cache/environments" "$here/cache/"
    (cd "$here/debs" && apt-get download libvulkan1)
    du -sh "$here"
}

run() {
    local out="${1:?usage: scripts/device_check.sh run OUT_DIR [--allow-cpu]}"
    local allow_cpu="${2:-}"
    local count="${PDHUMAN_DEVICE_COUNT:-2000}"
    if [ ! -x "$bin" ]; then
        echo "device_check: $bin is missing; run 'scripts/device_check.sh prepare' where cargo is" >&2
        exit 1
    fi
    if ! ldconfig -p | grep -q 'libvulkan\.so\.1'; then
        for deb in "$here"/debs/*.deb; do dpkg -x "$deb" /; done
        ldconfig
    fi
    local nvidia_icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
    if [ -z "${VK_DRIVER_FILES:-}" ] && [ -f "$nvidia_icd" ]; then
        export VK_DRIVER_FILES="$nvidia_icd"
    fi
    export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}" PDHUMAN_CACHE_DIR="$PWD/$here/cache"
    mkdir -p "$out"

    # The adapter first, from a one-sample bench, so a CPU adapter costs seconds, not the run.
    local adapter
    adapter=$("$bin" bench --count 1 --frames 1 | grep '^adapter:' || true)
    {
        echo "cores: $(nproc)"
        nvidia-smi -L 2>/dev/null || echo "nvidia-smi: none"
        echo "$adapter"
    } >"$out/machine.txt"
    cat "$out/machine.txt"
    case "$adapter" in
    "") echo "device_check: pdhuman opened no Vulkan adapter" >&2; exit 3 ;;
    *llvmpipe*)
        if [ "$allow_cpu" != --allow-cpu ]; then
            echo "device_check: the adapter is lavapipe, a CPU renderer: no GPU to measure (--allow-cpu runs anyway)" >&2
            exit 3
        fi
        ;;
    esac

    "$bin" bench --count "$count" --frames 600 2>&1 | tee "$out/bench.txt"
    local dataset
    dataset=$(mktemp -d)
    rm -rf "$dataset"
    "$bin" generate --recipe manifests/pdhuman.toml --count "$count" --out "$dataset" --quiet
    local verdict=0
    "$bin" check "$dataset" 2>&1 | tee "$out/check.txt" || verdict=$?
    rm -rf "$dataset"
    {
        echo "$adapter"
        grep -E '^(end to end|CPU per sample|the render thread)|render only|pipelined' "$out/bench.txt"
        echo "check of $count train and $count test samples: $(tail -n 1 "$out/check.txt") (exit $verdict)"
    } | tee "$out/summary.txt"
    return "$verdict"
}

case "${1:-}" in
prepare) prepare ;;
run) shift; run "$@" ;;
*)
    echo "usage: scripts/device_check.sh prepare | run OUT_DIR [--allow-cpu]" >&2
    exit 2
    ;;
esac
