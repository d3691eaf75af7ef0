"""PyBullet, imported without its ``pybullet build time: ...`` line on stderr.

The line comes from PyBullet's C module initialisation, past Python's ``sys.stderr``, and
lands inside progress bars; anything else printed while importing is passed on. Import
``pybullet`` and ``BulletClient`` from here (``from .bullet import pybullet``), never directly.
"""

from __future__ import annotations

from ..common.c_stdout import c_stderr_captured, pass_on

IMPORT_NOISE = ("pybullet build time:",)

with c_stderr_captured() as _printed:
    import pybullet  # noqa: E402
    from pybullet_utils.bullet_client import BulletClient  # noqa: E402  (imports pybullet)
pass_on(_printed.text, noise=IMPORT_NOISE)

__all__ = ["BulletClient", "pybullet"]
