#!/usr/bin/env bash
# Regenerates the figures of docs/reproduction.md from fresh runs (PNG; SVGs alongside in out/).
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
slung=target/release/slung
mkdir -p out/figures
for s in paper-exp1 paper-exp2 paper-exp3 paper-load-stabilisation paper-fig2 forest ground-take-off-set-down; do
  $slung run scenarios/$s.toml -o out/figures/$s.mcap -q
  $slung plot out/figures/$s.mcap -o out/figures/$s
done
sed 's/^kind = "paper"/kind = "anticipating"/' scenarios/paper-exp3.toml > out/figures/paper-exp3-anticipating.toml
$slung run out/figures/paper-exp3-anticipating.toml -o out/figures/paper-exp3-anticipating.mcap -q
$slung compare out/figures/paper-exp3.mcap out/figures/paper-exp3-anticipating.mcap -o out/figures/compare-exp3
copy() { cp "out/figures/$1/$2.png" "docs/figures/$1-$2.png"; }
copy paper-exp1 positions
copy paper-exp1 load_angles
copy paper-exp2 top_view
copy paper-exp2 positions
copy paper-exp3 top_view
copy paper-exp3 positions
copy paper-exp3 load_angles
copy paper-exp3 speed_clearance_forces
copy paper-load-stabilisation load_angles
copy paper-fig2 top_view
copy forest top_view
copy compare-exp3 compare_top_view
copy ground-take-off-set-down cable
# Two of the anticipating field's contacts in a 1,000/ha forest, with the lattice planner
# through the same forest (replicates 22 and 24 of batch seed 2020; docs/avoidance.md).
printf 'base = "../../scenarios/forest.toml"\nseed = 2020\nruns_per_point = 30\nlogs = true\n[grid]\n"forest.density_per_ha" = [1000.0]\n"avoidance.kind" = ["anticipating", "lattice_planner"]\n' > out/figures/cases.toml
$slung batch out/figures/cases.toml -o out/figures/cases -q || true   # collisions are results
for pair in "return-into-trunk 22 52 5,16" "thin-trunk-ahead 24 54 25,37"; do
  set -- $pair
  mkdir -p out/figures/case-$1
  cp "$(printf 'out/figures/cases/logs/run-%06d.mcap' "$2")" out/figures/case-$1/anticipating.mcap
  cp "$(printf 'out/figures/cases/logs/run-%06d.mcap' "$3")" out/figures/case-$1/lattice_planner.mcap
  $slung compare out/figures/case-$1/anticipating.mcap out/figures/case-$1/lattice_planner.mcap -o out/figures/case-$1 --window "$4"
  cp out/figures/case-$1/compare_top_view.png docs/figures/forest-case-$1.png
done
