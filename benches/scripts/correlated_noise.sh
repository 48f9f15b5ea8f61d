#!/usr/bin/env bash
# The defaults and the Butterworth pipeline on the four-DOF mechanism sampled at 100 and
# 250 Hz, its markers with white noise or AR(1) noise of the same 3 mm standard deviation and
# a 20 ms correlation time (docs/ACCURACY.md, "Correlated marker noise at high rates"). Prints
# one line per run: rate, noise, smoothing, the spline's half-power frequency, the mean
# joint-torque RMS error against the truth, interior and over all frames (N·m).
#
#   bash benches/scripts/correlated_noise.sh            # needs python3 with numpy
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
k="${KINECON:-$root/target/release/kinecon}"
m="$root/examples/four_dof/model.json"
w="${WORK:-$(mktemp -d)}"
for r in 100 250; do
  "$k" synth --rate "$r" --duration 10 --noise-mm 0 --out "$w/t$r" > /dev/null
  python3 "$root/benches/scripts/marker_noise.py" "$w/t$r/markers_true.trc" "$w/t$r/white.trc" 3 0 1
  python3 "$root/benches/scripts/marker_noise.py" "$w/t$r/markers_true.trc" "$w/t$r/ar.trc" 3 0.02 1
done
score() { # out label
  python3 -c "
import json, sys
r = json.load(open('$1/report.json')); a = r['accuracy']
s = r['resolved']['smoother']; hp = s.get('half_power_hz', {}).get('median')
print('$2', 'half-power %.2f Hz' % hp if hp else '', 'torque interior %.4f all %.4f' % (
    a['corrected_interior']['torque_mean'], a['corrected_all']['torque_mean']))"
}
for r in 100 250; do for n in white ar; do
  for sf in 0.1 1 10 100 1000; do
    echo "{\"smoother\": {\"kind\": \"spline\", \"order\": 5, \"shared_lambda\": true, \"smoothing_factor\": $sf}}" > "$w/sf.json"
    "$k" process -q --no-plots --model "$m" --markers "$w/t$r/$n.trc" --forces "$w/t$r/external_forces.mot" \
      --truth "$w/t$r" --settings "$w/sf.json" --out "$w/o" > /dev/null
    score "$w/o" "$r Hz $n spline smoothing_factor $sf"
  done
  for c in 3 4 5 6 8; do
    "$k" process -q --no-plots --model "$m" --markers "$w/t$r/$n.trc" --forces "$w/t$r/external_forces.mot" \
      --truth "$w/t$r" --cutoff-hz "$c" --out "$w/o" > /dev/null
    score "$w/o" "$r Hz $n Butterworth $c Hz"
  done
done; done
