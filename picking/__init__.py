"""Closed-loop picking benchmark: planners from depth images, executed in PyBullet.

This package joins two sides (DESIGN.md): the PyBullet clutter scenes and the Panda
hand live in ``sim/`` (which takes a planner as a plain callable), the GG-CNN lives in
``model/``; ``picking/`` provides the planners, the pixel-to-grasp conversion, the
figures and the command line that wire them together.
"""
