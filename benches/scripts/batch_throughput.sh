#!/usr/bin/env bash
# Trials per minute of `kinecon batch` (issue 24 §2; docs/PERFORMANCE.md, "Batch").
#   benches/scripts/batch_throughput.sh [N_SYNTHETIC=1000] [WORK=/tmp/kinecon-batch]
# 1. N synthetic four-DOF trials (`kinecon synth`, 201 frames at 100 Hz, 3 mm noise, seeds
#    1..N) in one manifest, processed with the defaults (no plots);
# 2. the shared real trials, each calibrated from its template (`kinecon gait` rows):
#    subject01 (static trial), walking2.c3d, BTK's Gait.c3d (Plug-in Gait; subject
#    measurements rounded, not the test's), ezc3d's Qualisys.c3d (IOR/CAST).
# Prints the batch's own summary line (trials/min) for each.
set -euo pipefail
cd "$(dirname "$0")/../.."
N=${1:-1000}
W=${2:-/tmp/kinecon-batch}
K=target/release/kinecon
R=$(cd ../shared/data/real && pwd)
cargo build --release -p cli --quiet
rm -rf "$W" && mkdir -p "$W/syn"
cp examples/four_dof/model.json "$W/syn/model.json"
echo "name,model,markers,forces,no_plots" > "$W/syn/trials.csv"
for s in $(seq 1 "$N"); do
  "$K" synth --noise-mm 3 --seed "$s" --out "$W/syn/t$s" > /dev/null
  echo "t$s,model.json,t$s/markers_noisy.trc,t$s/external_forces.mot,true" >> "$W/syn/trials.csv"
done
echo "== $N synthetic four-DOF trials"
"$K" batch --quiet --manifest "$W/syn/trials.csv" --out "$W/syn/out"
M=$(pwd)/models
G=$R/opensim-models_Gait2392
cat > "$W/real.csv" <<CSV
name,template,static,from_trial,markers,forces,mass,subject,no_plots
subject01,$M/subject01/template.json,$G/subject01_static.trc,,$G/subject01_walk1.trc,$G/subject01_walk1_grf.mot,72.6,,true
walking2,$M/walking2/template.json,,true,$R/opensim-core/walking2.c3d,,64.4,,true
btk_gait,$M/plugin_gait/template.json,,true,$R/BTKData/Gait.c3d,,70,marker_diameter=0.014;knee_width_r=0.1;knee_width_l=0.1;ankle_width_r=0.07;ankle_width_l=0.07;leg_length_r=0.9;leg_length_l=0.9,true
qualisys,$M/ior_cast/template.json,,true,$R/ezc3d-testFiles/Qualisys.c3d,,70,,true
CSV
echo "== the shared real trials"
"$K" batch --quiet --manifest "$W/real.csv" --out "$W/real_out"
cat "$W/real_out/summary.csv"
