"""bpy tier: Blender as a Python module in background mode.

Every test here starts from factory settings with an empty scene. Tests marked
``compat`` also run under the other Blender versions the project supports (bpy 4.2
LTS and the newest bpy); see scripts/test.sh.
"""

import bpy  # a missing bpy must fail this tier, not skip it
import pytest


def pytest_collection_modifyitems(items):
    for item in items:
        if "tests/blender" in str(item.fspath).replace("\\", "/"):
            item.add_marker(pytest.mark.blender)


@pytest.fixture(autouse=True)
def factory_scene():
    """Reset Blender to factory settings with an empty scene before each test."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene


@pytest.fixture
def registered_addon():
    """The add-on registered for the test, unregistered afterwards."""
    import bingrasp

    bingrasp.register()
    yield bingrasp
    bingrasp.unregister()


# bpy 4.2 as a Python module crashes (SIGSEGV) while the interpreter shuts down once any
# property with an update callback has been registered, even after unregistering it
# (a teardown bug of the 4.2 module build; Blender 4.2 itself and bpy 4.3+ are fine).
# The tests have finished and every report is written by then, so under bpy < 4.3 the
# session ends with os._exit and pytest's own exit status.
BPY_TEARDOWN_CRASHES = bpy.app.version < (4, 3, 0)


def pytest_sessionfinish(session, exitstatus):
    session.config._bingrasp_exitstatus = int(exitstatus)


def pytest_unconfigure(config):
    if BPY_TEARDOWN_CRASHES and hasattr(config, "_bingrasp_exitstatus"):
        import os
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config._bingrasp_exitstatus)
