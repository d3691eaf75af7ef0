#!/usr/bin/env bash
# Set up and run the whole test suite: pure Python, PyBullet (DIRECT), bpy (background),
# cross-side integration, Ray (farm/), then the add-on tests again under bpy 4.2 LTS and the newest bpy.
# Exits non-zero if any tier fails or runs no test.
set -uo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
set -e
setup_main_venv
setup_compat_venvs
set +e

reports=$(mktemp -d)
failed_tiers=()
run_tier() {
    # run_tier NAME PYTHON PYTEST_ARGS...
    local name="$1" py="$2"
    shift 2
    echo
    echo "=== tier: $name ==="
    "$py" -m pytest -q -p no:cacheprovider --junitxml="$reports/$name.xml" "$@"
    local rc=$?
    if [ $rc -ne 0 ]; then
        failed_tiers+=("$name (pytest exit $rc)")
    fi
}

run_tier pure .venv/bin/python tests/unit
run_tier pybullet .venv/bin/python tests/pybullet
run_tier blender-5.0 .venv/bin/python tests/blender
run_tier integration .venv/bin/python tests/integration
# farm: Ray Core (the optional extra `farm`, part of `all`): a local cluster on the loopback interface only
if .venv/bin/python -c "import ray" >/dev/null 2>&1; then
    run_tier farm .venv/bin/python tests/farm
else
    echo
    echo "=== tier: farm === SKIPPED: Ray cannot be imported in .venv (install it with: .venv/bin/pip install -e '.[farm]')"
fi
run_tier blender-4.2 .venv-bpy42/bin/python tests/blender -m compat
run_tier blender-5.2 .venv-bpy52/bin/python tests/blender -m compat

echo
.venv/bin/python scripts/summarise_junit.py "$reports"/*.xml
rm -rf "$reports"
if [ ${#failed_tiers[@]} -ne 0 ]; then
    echo "failed tiers: ${failed_tiers[*]}"
    exit 1
fi
