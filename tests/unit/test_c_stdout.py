"""common/c_stdout.py: what C code prints on fd 1 is caught, known noise dropped, the rest passed on."""

import io
import subprocess
import sys

from bingrasp.common.c_stdout import is_noise, pass_on

SCRIPT = """
import os, sys
from bingrasp.common.c_stdout import c_stdout_captured
print("mine before", flush=True)
with c_stdout_captured() as printed:
    os.write(1, b"argv[0]=\\n")           # what a C library prints, past sys.stdout
    print("python inside", flush=True)  # Python's own print goes through fd 1 too
print("mine after")
sys.stderr.write("captured=" + repr(printed.text))
"""


def test_fd1_output_is_captured_and_the_callers_lines_stay_in_order():
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["mine before", "mine after"]
    assert "captured='argv[0]=\\npython inside\\n'" in proc.stderr


def test_noise_is_dropped_and_errors_pass_on():
    text = (
        "00:02.697  render           | Saved: '/tmp/x.png'\n Time: 00:00.41 (Saving: 00:00.01)\n"
        "argv[0]=\n\nError: cannot write /tmp/x.png: permission denied\n"
    )
    out = io.StringIO()
    pass_on(text, noise=("Saved:", "Time:", "argv[0]="), stream=out)
    assert out.getvalue() == "Error: cannot write /tmp/x.png: permission denied\n"
    assert is_noise("00:01.000  render  | Saved: 'a.png'", ("Saved:",)) and not is_noise("Saved nothing", ("Saved:",))


STDERR_SCRIPT = """
import os, sys
from bingrasp.common.c_stdout import c_stderr_captured, pass_on
sys.stderr.write("mine before\\n")
with c_stderr_captured() as complained:
    os.write(2, b"EGL Error (0x3009): EGL_BAD_MATCH: Arguments are inconsistent\\nreal trouble\\n")
pass_on(complained.text, noise=("EGL Error (0x3009)",))
sys.stderr.write("mine after\\n")
"""


def test_fd2_noise_is_dropped_and_the_rest_passed_on_in_order():
    proc = subprocess.run([sys.executable, "-c", STDERR_SCRIPT], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == ["mine before", "real trouble", "mine after"]
