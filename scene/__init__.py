"""The plain scene core (numpy and the standard library, no bpy).

A scene is planned here once and viewed by others: ``addon/`` builds the plan in
Blender and renders it, the picking benchmark builds it in PyBullet, ``model/`` and
``dataset/`` read what :mod:`.dataset_writer` wrote. Modules: :mod:`.config` (scene,
render and sensor sections), :mod:`.plan` (the plan records), :mod:`.sampling` and
:mod:`.rules` (drawing a plan), :mod:`.carrier_geometry`, :mod:`.spawn`,
:mod:`.reachability`, :mod:`.annotation`, :mod:`.dataset_writer`, :mod:`.sensors`,
:mod:`.shapes`, :mod:`.silhouette`, :mod:`.library` and :mod:`.builtin_library`, the
library panel's display logic (:mod:`.glyphs`, :mod:`.grasp_filter`,
:mod:`.config_prop_spec`), and the synthetic dataset maker for work without Blender
(:mod:`.synthetic`, with its ray caster, grasp library and composer).
"""
