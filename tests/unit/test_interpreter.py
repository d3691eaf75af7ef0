"""The simulation-interpreter check (pure Python: it runs a subprocess, no bpy)."""

import sys

from bingrasp.common.interpreter import check_interpreter


def test_reports_found_and_missing_modules():
    report = check_interpreter(sys.executable, modules=("json", "no_such_module_bingrasp"))
    assert not report.ok
    assert "json" in report.found
    assert "no_such_module_bingrasp" in report.missing
    assert "no_such_module_bingrasp" in report.summary()


def test_all_found_is_ok():
    report = check_interpreter(sys.executable, modules=("json", "numpy"))
    assert report.ok and report.python_version == "{}.{}.{}".format(*sys.version_info[:3])


def test_missing_file_is_a_clear_error(tmp_path):
    report = check_interpreter(str(tmp_path / "python-does-not-exist"))
    assert not report.ok and "not found" in report.error


def test_not_a_python(tmp_path):
    fake = tmp_path / "fake-python"
    fake.write_text("#!/bin/sh\necho hello\n")
    fake.chmod(0o755)
    report = check_interpreter(str(fake))
    assert not report.ok and "not a working Python" in report.error
