#!/usr/bin/env bash
# Sets up a fresh machine and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/venv.sh
# results/ is this script's own output: --force replaces an earlier run there.
"$DELTAEST_VENV/bin/deltaest" reproduce --out results --force "$@"
