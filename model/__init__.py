"""bingrasp.model: GG-CNN (Morrison et al. 2018) on bingrasp depth images and grasp rectangles.

Pure numpy modules (usable without torch): rect, metric, maps, postprocess, splits,
config, data, augment, depth_io, evaluate, overlay (the synthetic dataset maker is scene/synthetic.py). torch lives in
networks, engine, checkpoint, train and predict. Command line: ``python -m bingrasp.model``.
"""
