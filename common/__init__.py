"""Plain-Python code shared by every side of bingrasp (numpy and the standard library only).

Nothing here imports bpy, pybullet, trimesh or torch: the Blender add-on, the
simulation and the network all read the same file formats through these modules.
"""
