#!/usr/bin/env bash
# Interleaved A/B of `kinecon process` builds on the 6001-frame trial of
# `kinecon synth --duration 60` (docs/PERFORMANCE.md, "Session 10"): ROUNDS rounds, each
# running every given binary once, in the given order in odd rounds and in the reverse
# order in even ones, so that a slow minute of the host and the position in a round fall on
# all of them alike. Prints, per argument (the same binary given twice is two entries: an
# A/A check of the noise), the median and mean wall time, the mean user and system CPU
# time, and the machine's steal share over the whole comparison.
#
#   bash benches/scripts/ab_process.sh OLD_KINECON NEW_KINECON [MORE ...]
#   ROUNDS=30 bash benches/scripts/ab_process.sh /tmp/kinecon-old target/release/kinecon
#
# A binary of an earlier commit: `git worktree add /tmp/old <commit>`, then
# `cargo build --release -p cli --manifest-path /tmp/old/Cargo.toml --target-dir /tmp/old/target`
# (its own target directory, so that it does not overwrite this build's binary) and
# `cp /tmp/old/target/release/kinecon /tmp/kinecon-old`. An argument may also be a wrapper
# script that sets an environment (e.g. RAYON_NUM_THREADS) and runs `exec kinecon "$@"`.
set -euo pipefail
[ "$#" -ge 1 ] || { echo "usage: $0 KINECON [KINECON ...]" >&2; exit 2; }
root="$(cd "$(dirname "$0")/../.." && pwd)"
rounds="${ROUNDS:-20}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
model="$root/examples/four_dof/model.json"
"$1" synth --duration 60 --out "$work/trial" > /dev/null

# jiffies, steal_since
source "$root/benches/scripts/steal.sh"
j0="$(jiffies)"
bins=("$@")
n="${#bins[@]}"
for r in $(seq "$rounds"); do
  for k in $(seq 0 $((n - 1))); do
    # odd rounds in the given order, even rounds reversed
    i=$(( r % 2 == 1 ? k : n - 1 - k ))
    b="${bins[$i]}"
    rm -rf "$work/out"
    # wall time to the microsecond, user and system time from the kernel's accounting
    python3 -c '
import os, subprocess, sys, time
t = time.perf_counter()
p = subprocess.Popen(sys.argv[3:], stdout=subprocess.DEVNULL)
_, status, ru = os.wait4(p.pid, 0)
w = time.perf_counter() - t
code = os.waitstatus_to_exitcode(status)
if code != 0:
    sys.exit(f"{sys.argv[2]} failed (exit status {code})")
print(sys.argv[1], f"{w:.6f}", f"{ru.ru_utime:.6f}", f"{ru.ru_stime:.6f}", sys.argv[2], sep="\t")' \
      "$i" "$b" "$b" process --model "$model" --markers "$work/trial/markers_noisy.trc" \
      --forces "$work/trial/external_forces.mot" --out "$work/out" -q
  done
done > "$work/runs.tsv" # (a failing run stops the script here, before any summary)
python3 -c '
import collections, statistics, sys
d = collections.defaultdict(list)
name = {}
for line in open(sys.argv[1]):
    i, w, u, s, b = line.rstrip("\n").split("\t")
    name[int(i)] = b
    d[int(i)].append((float(w), float(u), float(s)))
for i in sorted(d):
    v = d[i]
    w = [x[0] * 1e3 for x in v]
    print(f"{i + 1}. {name[i]}: wall median {statistics.median(w):.1f} ms, mean {statistics.mean(w):.1f} ms; "
          f"user {1e3 * statistics.mean(x[1] for x in v):.1f} ms, "
          f"system {1e3 * statistics.mean(x[2] for x in v):.1f} ms (n = {len(v)})")' "$work/runs.tsv"
echo "steal over the comparison: $(steal_since "$j0") %"
