"""scripts/_env.sh: the set-up's own checks (bash)."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _env_sh(call: str, cwd: Path):
    return subprocess.run(["bash", "-c", f'. "{ROOT}/scripts/_env.sh"; {call}'], cwd=cwd, capture_output=True, text=True, timeout=30)


def test_too_little_disk_space_is_named_before_installing(tmp_path):
    target = tmp_path / "not" / "made" / ".venv"  # checked on the nearest folder that exists
    refused = _env_sh(f'need_free_space "{target}" 1000000', tmp_path)
    assert refused.returncode == 1
    assert f"installing into {target} needs about 1000000 GB free" in refused.stderr
    assert f"disk holding {tmp_path}" in refused.stderr and "pip cache purge" in refused.stderr
    assert not target.parent.exists()  # nothing made
    assert _env_sh(f'need_free_space "{target}" 0', tmp_path).returncode == 0
