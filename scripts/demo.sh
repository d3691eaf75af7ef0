#!/usr/bin/env bash
# Set up .venv and run the main job on the built-in objects:
# grasp simulation -> bin scenes in Blender -> GG-CNN training -> report and pictures.
# Outputs go to outputs/demo/ (override with --out DIR); the last lines print where.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
setup_main_venv
exec .venv/bin/python -m bingrasp "$@"
