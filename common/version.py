"""bingrasp's version, written into every output it makes (libraries, datasets, models).

It matches ``pyproject.toml`` and ``blender_manifest.toml`` (a test checks the three agree).
"""

__version__ = "0.1.0"
