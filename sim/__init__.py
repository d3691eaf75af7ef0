"""bingrasp.sim: the grasp simulation (pipeline steps 1 to 3) and its command line.

Meshes in (:mod:`.meshes`, :mod:`.builtins`), convex parts for the dynamics
(:mod:`.decompose`), skeleton and k-means grasp centres (:mod:`.skeleton`), candidate
poses by ray casting (:mod:`.candidates`), randomised Panda trials in PyBullet
(:mod:`.gripper`, :mod:`.world`, :mod:`.parameters`, :mod:`.trials`, :mod:`.stats`), the
grasp library writer (:mod:`.library_writer`; the reader is ``common/library.py``), the
run (:mod:`.pipeline`, :mod:`.progress`) and the analysis (:mod:`.report`).
``python -m bingrasp.sim --help`` for the command line. Importing this package
imports nothing heavy.
"""
