"""bpy tier: Blender as a Python module in background mode.

Every test here starts from factory settings with an empty scene. Tests marked
``compat`` also run under the other Blender versions the project supports (bpy 4.2
LTS and the newest bpy); see scripts/test.sh.
"""

import pytest

import bpy  # a missing bpy must fail this tier, not skip it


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
