#!/usr/bin/env bash
# Peak memory and time of `kinecon process` on long four-DOF trials (docs/PERFORMANCE.md,
# "Long trials"): for each frame count, `kinecon synth` writes the trial (100 Hz), then
# `kinecon process` runs on it under /usr/bin/time -v. Prints one markdown row per trial:
# frames, peak RSS (MB), RSS per frame (KB), wall time (s), user CPU time (s), user CPU
# time per frame (µs), and the same for `synth`.
#
#   bash benches/scripts/long_four_dof.sh                      # 1e4 1e5 2.5e5 1e6 frames
#   FRAMES="10000 100000" KINECON=/path/to/kinecon bash benches/scripts/long_four_dof.sh
#
# Wall times on a shared machine are noisy; peak RSS and user CPU time are the robust ones.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
k="${KINECON:-$root/target/release/kinecon}"
frames_list="${FRAMES:-10000 100000 250000 1000000}"
work="${WORK:-$(mktemp -d)}"
model="$root/examples/four_dof/model.json"

# prints "peak_kb wall_s user_s" of the command
measure() {
  local log="$work/time.log"
  /usr/bin/time -v -o "$log" "$@" > /dev/null
  local rss wall user
  rss="$(awk -F': ' '/Maximum resident set size/{print $2}' "$log")"
  user="$(awk -F': ' '/User time/{print $2}' "$log")"
  wall="$(awk -F': ' '/Elapsed \(wall clock\)/{print $2}' "$log" |
    awk -F: '{ if (NF == 3) print $1*3600 + $2*60 + $3; else print $1*60 + $2 }')"
  echo "$rss $wall $user"
}

echo "| frames | process peak RSS MB | KB/frame | wall s | user s | user µs/frame | synth peak RSS MB | synth user s |"
echo "|---:|---:|---:|---:|---:|---:|---:|---:|"
for f in $frames_list; do
  d="$(python3 -c "print(($f - 1) / 100)")"
  read -r s_rss _s_wall s_user < <(measure "$k" synth --duration "$d" --out "$work/t$f")
  read -r p_rss p_wall p_user < <(measure "$k" process -q --no-plots --model "$model" \
    --markers "$work/t$f/markers_noisy.trc" --forces "$work/t$f/external_forces.mot" \
    --out "$work/o$f")
  python3 -c "
f, pr, pw, pu, sr, su = $f, $p_rss, $p_wall, $p_user, $s_rss, $s_user
print(f'| {f:,} | {pr/1024:.0f} | {pr*1.024/f:.2f} | {pw:.1f} | {pu:.1f} | {pu*1e6/f:.1f} | {sr/1024:.0f} | {su:.1f} |')"
  rm -rf "$work/t$f" "$work/o$f"
done
