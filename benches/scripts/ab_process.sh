#!/usr/bin/env bash
# Interleaved A/B of `kinecon process` builds on the 6001-frame trial of
# `kinecon synth --duration 60` (docs/PERFORMANCE.md, "Session 10"): ROUNDS rounds, each
# running every given binary once in turn, so that a slow minute of the host falls on all
# of them alike. Prints, per binary, the median and mean wall time, the mean user and
# system CPU time, and the machine's steal share over the whole comparison.
#
#   bash benches/scripts/ab_process.sh OLD_KINECON NEW_KINECON [MORE ...]
#   ROUNDS=30 bash benches/scripts/ab_process.sh /tmp/old/kinecon target/release/kinecon
#
# A binary of an earlier commit: `git worktree add /tmp/old <commit>` and
# `cargo build --release -p cli --manifest-path /tmp/old/Cargo.toml`. Any argument may also
# be a wrapper script that sets an environment (e.g. RAYON_NUM_THREADS) and execs kinecon.
set -euo pipefail
[ "$#" -ge 1 ] || { echo "usage: $0 KINECON [KINECON ...]" >&2; exit 2; }
root="$(cd "$(dirname "$0")/../.." && pwd)"
rounds="${ROUNDS:-20}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
model="$root/examples/four_dof/model.json"
"$1" synth --duration 60 --out "$work/trial" > /dev/null

jiffies() { awk '/^cpu /{t = 0; for (i = 2; i <= 9 && i <= NF; i++) t += $i; print (NF >= 9 ? $9 : 0), t}' /proc/stat; }
j0="$(jiffies)"
for _ in $(seq "$rounds"); do
  for b in "$@"; do
    rm -rf "$work/out"
    # wall time to the microsecond, user and system time from the kernel's accounting
    python3 -c '
import os, subprocess, sys, time
t = time.perf_counter()
p = subprocess.Popen(sys.argv[2:], stdout=subprocess.DEVNULL)
_, status, ru = os.wait4(p.pid, 0)
w = time.perf_counter() - t
if status != 0:
    sys.exit(f"{sys.argv[1]} failed")
print(sys.argv[1], f"{w:.6f}", f"{ru.ru_utime:.6f}", f"{ru.ru_stime:.6f}")' "$b" \
      "$b" process --model "$model" --markers "$work/trial/markers_noisy.trc" \
      --forces "$work/trial/external_forces.mot" --out "$work/out" -q
  done
done | python3 -c '
import collections, statistics, sys
d = collections.defaultdict(list)
order = []
for line in sys.stdin:
    b, w, u, s = line.split()
    if b not in d:
        order.append(b)
    d[b].append((float(w), float(u), float(s)))
for b in order:
    v = d[b]
    w = [x[0] * 1e3 for x in v]
    print(f"{b}: wall median {statistics.median(w):.1f} ms, mean {statistics.mean(w):.1f} ms; "
          f"user {1e3 * statistics.mean(x[1] for x in v):.1f} ms, "
          f"system {1e3 * statistics.mean(x[2] for x in v):.1f} ms (n = {len(v)})")'
jiffies | awk -v j0="$j0" '{split(j0, a, " "); d = $2 - a[2]
  printf "steal over the comparison: %s %%\n", (d > 0 ? sprintf("%.1f", 100 * ($1 - a[1]) / d) : "-")}'
