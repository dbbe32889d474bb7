#!/usr/bin/env bash
# One-factor-at-a-time study of the truth-plant effects (docs/ONE_FACTOR.md).
#
# For each effect alone (on top of the ideal bench), runs the eight paper scenarios with
# `gantry run` and collects steady-state e_s / e_x RMS and the status into one CSV.
#   scripts/one-factor.sh [OUT_DIR]      (default out/one-factor; needs a release build:
#                                          cargo build --release -p gantry-cli)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
gantry=${GANTRY:-$root/target/release/gantry}
out=${1:-$root/out/one-factor}
mkdir -p "$out/scenarios"
declare -A eff=(
  [none]=""
  [stiction]=$'[truth.friction]\nmodel = "stiction"'
  [bending]=$'[truth.beam.bending]'
  [torsion]=$'[truth.beam.torsion]'
  [ripple]=$'[truth.drive]\ncurrent_loop = false\nforce_constant_tolerance = 0.0\n[truth.drive.ripple]'
  [cogging]=$'[truth.drive]\ncurrent_loop = false\nforce_constant_tolerance = 0.0\n[truth.drive.cogging]'
  [current_loop]=$'[truth.drive]\nforce_constant_tolerance = 0.0'
  [kf_tolerance]=$'[truth.drive]\ncurrent_loop = false'
  [cable]=$'[truth.disturbances.cable]'
  [base]=$'[truth.disturbances.base]'
  [payload]=$'[truth.disturbances.payload]'
  [interpolation]=$'[truth.interpolation]'
  [noise]=$'[sensors]\nnoise_std_m = 1e-7'
  [delay]=$'[sim]\ncomputation_delay = true'
  [all]=$'[truth]\npreset = "realistic"\n[sim]\ncomputation_delay = true\n[sensors]\nnoise_std_m = 1e-7'
)
order=(none stiction bending torsion ripple cogging current_loop kf_tolerance cable base payload interpolation noise delay all)
csv="$out/one-factor.csv"
echo "effect,run,reference,controller,ss_es_rms_um,ss_ex_rms_um,ss_tool_rms_um,status" > "$csv"
for e in "${order[@]}"; do
  for f in "$root"/scenarios/paper/*.toml; do
    name=$(basename "$f" .toml)
    sc="$out/scenarios/$e-$name.toml"
    # [sim]/[sensors] tables may not appear twice: the paper files have neither.
    { cat "$f"; printf '\n%s\n' "${eff[$e]}"; } > "$sc"
    "$gantry" run "$sc" --out "$out/runs/$e-$name" -q >/dev/null 2>&1 || true
    t="$out/runs/$e-$name/table.csv"
    if [[ -f $t ]]; then
      tail -n +2 "$t" | awk -F, -v e="$e" '{print e","$1","$2","$3","$11","$13","$19","$NF}' >> "$csv"
    else
      echo "$e,$name,,,,,,failed" >> "$csv"
    fi
  done
done
echo "wrote $csv"
