#!/usr/bin/env bash
# `kinecon process` against the NumPy implementation of ../shared/reference/numpy_method/ on
# the 6001-frame trial of `kinecon synth --duration 60`, in the same run: BLOCKS times
# (RUNS kinecon runs, then one NumPy run), then RUNS kinecon runs again. Prints each block's
# wall-time median and minimum, each NumPy run, and the ratio of each NumPy run to the
# kinecon medians on either side of it and to their mean (docs/PERFORMANCE.md, "Whole
# trial").
#
#   bash benches/scripts/whole_trial.sh            # 3 blocks of 10 runs
#   RUNS=7 BLOCKS=2 bash benches/scripts/whole_trial.sh
#
# Needs python3 with numpy and scipy. NumPy runs with BLAS on one thread, its fastest
# setting on the 2-core machine (its default threads are slower there).
#
# Each block also prints the share of the machine's CPU time the hypervisor gave to other
# guests while it ran (steal, from /proc/stat; 0 where the kernel does not count it): a
# virtual machine's two cores are not always both there, and kinecon runs on both while
# NumPy runs on one, so a block with steal says less about either.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
shared="${SHARED:-$root/../shared}"
runs="${RUNS:-10}"
blocks="${BLOCKS:-3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

cargo build --release -q -p cli --manifest-path "$root/Cargo.toml"
target="$(cargo metadata --format-version 1 --no-deps --manifest-path "$root/Cargo.toml" |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
k="$target/release/kinecon"
model="$root/examples/four_dof/model.json"
"$k" synth --duration 60 --out "$work/trial" > /dev/null
trial="$work/trial"

# wall time of one command, s (to the microsecond: /usr/bin/time rounds to 10 ms)
wall() {
  python3 -c '
import subprocess, sys, time
t = time.perf_counter()
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)
print(f"{time.perf_counter() - t:.6f}")' "$@"
}

# jiffies, steal_since
source "$root/benches/scripts/steal.sh"

kinecon_block() {
  local j0 m
  j0="$(jiffies)"
  # (assigned on its own, as in numpy_run, so that a failing run stops the script here)
  m="$(for _ in $(seq "$runs"); do
    rm -rf "$work/out"
    wall "$k" process --model "$model" --markers "$trial/markers_noisy.trc" \
      --forces "$trial/external_forces.mot" --out "$work/out" -q
  done | python3 -c '
import statistics, sys
w = [float(l) for l in sys.stdin if l.strip()]
print(f"{statistics.median(w):.4f} {min(w):.4f}")')"
  echo "kinecon $m $(steal_since "$j0")"
}

numpy_run() {
  local j0 t
  j0="$(jiffies)"
  # (assigned on its own, so that a failing NumPy run stops the script here)
  t="$(cd "$shared/reference/numpy_method" &&
    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 wall \
      python3 method.py --markers "$trial/markers_noisy.trc" \
      --forces "$trial/external_forces.mot" --out "$work/numpy")"
  echo "numpy $t $(steal_since "$j0")"
}

{
  for _ in $(seq "$blocks"); do
    kinecon_block
    numpy_run
  done
  kinecon_block
} | python3 -c '
import sys
rows = [l.split() for l in sys.stdin if l.strip()]
for r in rows:
    if r[0] == "kinecon":
        print(f"kinecon  median {float(r[1]):.4f} s  fastest {float(r[2]):.4f} s"
              f"  steal {r[3]} %")
    else:
        print(f"numpy    {float(r[1]):.2f} s  steal {r[2]} %")
for i, r in enumerate(rows):
    if r[0] == "numpy":
        side = [float(rows[j][1]) for j in (i - 1, i + 1)]
        n = float(r[1])
        print(f"numpy {n:.2f} s / kinecon medians beside it: "
              f"{n / max(side):.0f}-{n / min(side):.0f}x, "
              f"against their mean {n / (sum(side) / 2):.0f}x")
'
