#!/usr/bin/env bash
# Regenerate every figure that docs/results.md and docs/report.md show, from the commands that
# make them (run from the repository root after `pip install .`; about 5 minutes on 2 cores,
# most of it the 20 trainings of `hybridcv compare`). The study figures come from the shipped
# records (data/studies/paper.jsonl.gz), so they change only when that file does.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Fig. 1a-c: the networks A and B drawn from their specs; features 1 and 6 (1-based)
hybridcv figures --output "$tmp/fig1"
for f in fig1a fig1b fig1c; do cp "$tmp/fig1/$f.png" "docs/$f.png"; done

# Fig. 1d, 3a-c and Fig. 2 of the study's own networks A and B, from the shipped study
hybridcv report data/studies/paper.jsonl.gz -o "$tmp/report"
for f in fig1d fig3a fig3b fig3c; do cp "$tmp/report/$f.png" "docs/report_$f.png"; done
cp "$tmp/report/activations.png" docs/report_fig2_activations.png

# Fig. 2a-e: networks A and B, 10 seeds each, the trained panels at the paper's epoch 195
hybridcv compare --checkpoint-epochs 1,195 --epoch 195 -o "$tmp/compare" --quiet
cp "$tmp/compare/accuracy_curves.png" docs/compare_accuracy_curves.png
cp "$tmp/compare/activations.png" docs/compare_activations.png

# Fig. 4a/4b: the compare runs' networks at epoch 195 under weight noise
hybridcv noise "$tmp/compare" --per-gate --epoch 195 -o "$tmp/noise" -q
cp "$tmp/noise/fig4a_enob.png" docs/noise_fig4a.png
cp "$tmp/noise/fig4b_enob_per_gate.png" docs/noise_fig4b.png

# The ENOB distribution: every well-trained network A of the study x 3 noise seeds
hybridcv noise data/studies/paper.jsonl.gz --modes 2 --layers 1 --cutoff 11 --distribution \
  --per-gate --noise-seeds 3 -o "$tmp/enob" -q
cp "$tmp/enob/fig4c_enob_distribution.png" docs/report_enob_distribution.png

# The supplement's gate progression: network A (cutoff 11, seed 0), validation sample 0
hybridcv wigner data/studies/paper.jsonl.gz --modes 2 --layers 1 --cutoff 11 --seed 0 \
  -o "$tmp/wigner"
cp "$tmp/wigner/wigner.png" docs/wigner_A.png
echo "docs figures regenerated"
