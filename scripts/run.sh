#!/usr/bin/env bash
# Sets up a fresh machine and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/venv.sh
"$DELTAEST_VENV/bin/deltaest" reproduce --out results "$@"
