"""Reading a written bingrasp dataset: exports (COCO, BOP, Jacquard, Cornell), bias statistics, pictures, re-scoring.

Commands: ``python -m bingrasp.dataset export|stats|pictures|report|index|check|synthetic|rescore``
(see dataset/cli.py and dataset/README.md). Imports numpy, OpenCV, pycocotools,
matplotlib, sqlite3 and common/ only; never bpy, pybullet or torch.
"""
