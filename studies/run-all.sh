#!/usr/bin/env bash
# Regenerates every table of docs/reproduction.md (8 minutes on this 2-core machine).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out
cargo build --release --quiet
slung=target/release/slung
# The ablation ladder: its results are committed (tests/e2e/ladder.rs re-flies part of them).
$slung batch studies/ablation-ladder.toml -o studies/results/ablation-ladder -q || true
rm -f studies/results/ablation-ladder/runs.jsonl studies/results/ablation-ladder/aggregate.txt  # not committed
echo "## ablation-ladder"; cat studies/results/ablation-ladder/aggregate.md; echo
# The lattice planner in dense forests: committed too (tests/e2e/planner.rs computes the docs'
# table from them and re-flies part).
$slung batch studies/forest-planner.toml -o studies/results/forest-planner -q || true
rm -f studies/results/forest-planner/runs.jsonl studies/results/forest-planner/aggregate.txt  # not committed
echo "## forest-planner"; cat studies/results/forest-planner/aggregate.md; echo
# The team through the forest: committed with runs.jsonl too, whose summaries hold the team's
# whole block (tests/e2e/team.rs reads it); runs.csv has its closest vehicles and tracking error.
$slung batch studies/coop-forest.toml -o studies/results/coop-forest -q || true
rm -f studies/results/coop-forest/aggregate.txt  # not committed
echo "## coop-forest"; cat studies/results/coop-forest/aggregate.md; echo
for study in forest-planner-2ms forest-planner-tuning forest-planner-robustness attitude-loop forest-attitude-loop model-mismatch-forest model-mismatch-stabilisation forest-fields forest-compensation forest-geometric forest-load-geometric forest-gusts forest-motor-lag motor-lag forest-lidar \
  forest-navigation forest-navigation-lidar; do
  $slung batch studies/$study.toml -o out/$study -q || true   # collisions are results, not errors
  echo "## $study"; cat out/$study/aggregate.md; echo
done
for scenario in paper-exp2 paper-exp3 paper-fig2; do
  printf 'base = "../scenarios/%s.toml"\n[grid]\n"avoidance.kind" = ["paper", "anticipating", "none"]\n' "$scenario" > out/$scenario-fields.toml
  $slung batch out/$scenario-fields.toml -o out/$scenario-fields -q || true
  printf 'base = "../scenarios/%s.toml"\n[grid]\n"controller.pfl.load_compensation" = ["full", "static_weight"]\n"controller.pfl.swing_feedback" = [true, false]\n' "$scenario" > out/$scenario-compensation.toml
  $slung batch out/$scenario-compensation.toml -o out/$scenario-compensation -q || true
  printf 'base = "../scenarios/%s.toml"\n[grid]\n"controller.kind" = ["geometric"]\n' "$scenario" > out/$scenario-geometric.toml
  $slung batch out/$scenario-geometric.toml -o out/$scenario-geometric -q || true
  echo "## $scenario"; cat out/$scenario-fields/aggregate.md; tail -n +3 out/$scenario-compensation/aggregate.md; tail -n +3 out/$scenario-geometric/aggregate.md; echo
done
# Slack cable and ground: take-off speed and cable on the floor-to-floor delivery.
$slung batch studies/ground-cable.toml -o out/ground-cable -q || true
echo "## ground-cable (cable metrics in out/ground-cable/runs.csv)"; cat out/ground-cable/aggregate.md; echo
# Delivery by release: at hover (told, noticing, never), and the committed air-drop spreads.
$slung batch studies/release-notice.toml -o out/release-notice -q || true
echo "## release-notice (release columns in out/release-notice/runs.csv)"; cat out/release-notice/aggregate.txt; echo
for study in air-drop forest-air-drop release-detection; do
  $slung batch studies/$study.toml -o studies/results/$study -q || true
  rm -f studies/results/$study/runs.jsonl studies/results/$study/aggregate.txt  # not committed
  echo "## $study (tests/e2e/release.rs computes the docs' table from runs.csv)"; cat studies/results/$study/aggregate.md; echo
done
# The motor-lag case whose cable went slack, now with the hybrid cable.
{ sed 's/^\[load\]/[vehicle]\nmotor_time_constant_s = 0.08\n\n[load]/' scenarios/paper-exp3.toml; printf '\n[cable]\nmodel = "hybrid"\n'; } > out/exp3-lag80-hybrid.toml
echo "## exp3, 80 ms motor lag, hybrid cable"; $slung run out/exp3-lag80-hybrid.toml || true
