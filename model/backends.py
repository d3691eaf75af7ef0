"""Names of the inference backends (model/engine.py), importable without torch (model/config.py validates them)."""

BACKENDS = ("eager", "channels_last", "fused", "bf16", "torchscript", "onnx")
