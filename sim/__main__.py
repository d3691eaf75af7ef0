"""``python -m bingrasp.sim``: grasp simulation command line.

Commands::

    python -m bingrasp.sim run [MESHES...] --out LIBRARY [--unit mm] [--workers N] [--seed S]
                               [--config sim.toml] [--preset quick|full] [--cache DIR] [--force]
                               [--strict] [--progress-json] [--set SECTION.KEY=VALUE ...]
    python -m bingrasp.sim report LIBRARY [--out FOLDER]
    python -m bingrasp.sim builtins

``run`` with no meshes simulates the built-in objects (``--preset quick``: cube,
pyramid, ring, cylinder, box, sphere with fewer directions, about 3 minutes on 2
cores; ``full``, the default: all built-ins, thorough). MESHES are OBJ, STL, PLY,
GLB/GLTF or URDF files, or ``builtin:NAME``.

``--progress-json`` (for the Blender add-on, which starts this as a subprocess)
prints one JSON object per line on stdout instead of progress bars::

    {"event": "start", "objects_total": 6}
    {"event": "object", "object": "cube", "object_index": 0, "objects_total": 6, "done": 12, "total": 60, "stage": "trials", "fraction": 0.03}
    {"event": "error", "object": "broken", "source": "/path/broken.obj", "reason": "..."}
    {"event": "finished", "objects_done": 5, "objects_failed": 1, "library": "/abs/LIBRARY", "seconds": 95.2}
    {"event": "warning", "message": "warning: 1 object file(s) of ... left out of the index ...", "files": ["objects/x.json"]}

``stage`` is ``prepare``, ``trials``, ``skipped`` (already complete) or ``written``; the
``warning`` line, after ``finished``, comes only when the library holds unreadable object files;
``done``/``total`` count the object's candidates, ``fraction`` is the whole run's progress.
Exit status: 0 when every object was written or skipped, 1 when some failed (or,
with ``--strict``, when the library holds an object file that cannot be read), 2 on a
usage or configuration error, or when an object id is already held in the library by
another mesh (nothing is written then).

Nothing in the library is lost without a word: an object file that cannot be read is
kept, left out of index.json, listed there under ``unreadable`` and named in a warning
on stderr; the mesh repairs of each object written are shown after the run.
"""

from __future__ import annotations

import sys

from .cli import main

sys.exit(main())
