"""Render a bingrasp dataset headless (render farms).

    blender -b -P headless/generate.py -- --out D [--config C] [--library L] [--scenes N] [--seed S] [--shard I/K]
    python headless/generate.py --out D ...          (bpy from PyPI)
    python -m bingrasp.headless.generate --out D ...

Blender's own Python does not have bingrasp installed, so this script loads the
package from the folder it lives in before importing it.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def _bootstrap():
    """Import ``bingrasp``: the installed one, else the package this file belongs to."""
    root = Path(__file__).resolve().parent.parent
    try:
        import bingrasp  # noqa: F401

        if Path(bingrasp.__file__).resolve().parent == root:
            return
        del sys.modules["bingrasp"]
    except ImportError:
        pass
    spec = importlib.util.spec_from_file_location("bingrasp", root / "__init__.py", submodule_search_locations=[str(root)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["bingrasp"] = module
    spec.loader.exec_module(module)


def _argv():
    """Arguments after ``--`` (Blender passes its own before it), else everything after the script."""
    if "--" in sys.argv:
        return sys.argv[sys.argv.index("--") + 1 :]
    return sys.argv[1:]


def main(argv=None) -> int:
    _bootstrap()
    from bingrasp.headless.cli import main as cli_main

    return cli_main(_argv() if argv is None else argv)


if __name__ == "__main__":
    code = main()
    if code:
        sys.exit(code)
