"""Running a trained network fast: inference backends, devices and threads (torch).

Backends: ``eager`` (plain fp32 PyTorch, the reference), ``channels_last`` (fp32,
NHWC memory layout: oneDNN's fast path on CPUs), ``torchscript`` (fp32, traced and
frozen), ``onnx`` (fp32, ONNX Runtime; needs the ``onnx`` package to export),
``fused`` (fp32, GG-CNN rewritten into an equivalent faster module at construction:
heads fused, transposed convolutions as sub-pixel convolutions, see model/fast_ggcnn.py;
other networks fall back to ``channels_last``) and ``bf16`` (bfloat16 weights and
activations, channels-last; on CPUs with AMX/AVX-512 BF16 several times faster,
accuracy checked against fp32 by the benchmark and by ``evaluate --backend``). All
return float32 numpy heads (B, 4, H, W) (B, 5, H, W with the room head).
"""

from __future__ import annotations

import copy
import io
import os
import sys
import warnings

import numpy as np
import torch

from .backends import BACKENDS
from .networks import pad_to_multiple


def cpu_threads() -> int:
    """CPU cores this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not Linux
        return max(os.cpu_count() or 1, 1)


def resolve_device(device: str = "auto") -> torch.device:
    """``auto``: the first CUDA GPU when there is one, else the CPU."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} asked for, but torch sees no CUDA GPU; use --device cpu")
    return torch.device(device)


# oneDNN ISA caps (ONEDNN_MAX_CPU_ISA) that keep native bf16 instructions
_BF16_ISAS = {
    "AVX512_CORE_BF16",
    "AVX512_CORE_FP16",
    "AVX10_1_512",
    "AVX512_CORE_AMX",
    "AVX10_1_512_AMX",
    "AVX512_CORE_AMX_FP16",
    "AVX10_1_512_AMX_FP16",
    "DEFAULT",
    "ALL",
}


def native_bf16(device: str | torch.device = "cpu") -> bool:
    """Does ``device`` do bfloat16 natively (a CUDA GPU with bf16, or a CPU with AMX / AVX-512 BF16 as oneDNN sees it)?

    On an AVX2-only CPU bf16 is emulated: a training step ran ~6x and inference ~20x slower than fp32.
    ``ONEDNN_MAX_CPU_ISA=AVX2`` in the environment makes a newer CPU answer False here too.
    """
    device = torch.device(device) if isinstance(device, str) else device
    if device.type == "cuda":
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    isa = os.environ.get("ONEDNN_MAX_CPU_ISA", "").upper()
    if isa and isa not in _BF16_ISAS:
        return False
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def resolve_precision(precision: str, device: str | torch.device = "cpu") -> str:
    """``auto``: ``bf16`` where :func:`native_bf16`, else ``fp32``; other values pass through."""
    if precision == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    return precision


def default_backend(device: str | torch.device = "cpu") -> str:
    """The inference backend for the hardware: ``bf16`` where bf16 is native (AMX, AVX-512 BF16, a CUDA GPU), else
    ``fused`` (fp32, the fastest exact one on an AVX2-only EPYC, where bf16 inference ran ~20x slower; networks other
    than GG-CNN fall back to ``channels_last``). benchmarks/bench_ggcnn.py compares them on the machine at hand
    (figures in benchmarks/RESULTS.md)."""
    return "bf16" if native_bf16(device) else "fused"


def cpu_description() -> str:
    """'<CPU model>, <N> usable cores, ISA <torch capability>' for benchmark figures."""
    import platform

    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    isa = torch.backends.cpu.get_cpu_capability()
    env = os.environ.get("ONEDNN_MAX_CPU_ISA")
    return f"{model}, {cpu_threads()} usable cores, ISA {isa}{f' (ONEDNN_MAX_CPU_ISA={env})' if env else ''}, native bf16: {native_bf16('cpu')}"


def keep_freed_memory() -> bool:
    """Let glibc keep freed blocks up to 32 MiB in the heap (M_MMAP_THRESHOLD 32 MiB, M_TRIM_THRESHOLD 256 MiB).

    By default glibc gives blocks this large to the kernel on free and maps them afresh on the next call, and
    every page of an activation is then faulted in again: for the ``fused`` backend's 12 MB activations at
    300x300 that was ~6 of ~26 ms a call on one core. Process-wide, so only commands call it (predict, the
    benchmarks), never the library on its own; the price is a process that keeps its peak heap. Set
    MALLOC_MMAP_THRESHOLD_ in the environment to keep your own setting. False where it did nothing
    (not glibc, or the variable set)."""
    if "MALLOC_MMAP_THRESHOLD_" in os.environ or not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(-1, 256 << 20)) and bool(libc.mallopt(-3, 32 << 20))  # M_TRIM_THRESHOLD, M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        return False


def set_threads(threads: int = 0) -> int:
    """Set torch's intra-op threads (0: all usable cores); returns the count."""
    n = threads if threads > 0 else cpu_threads()
    torch.set_num_threads(n)
    return n


class Predictor:
    """Callable: normalised depth (B, 1, H, W) or (H, W) numpy -> raw heads (B, 4 or 5, H, W) float32.

    ``input_scale`` < 1 (a model trained with it, model.json "input_scale"): the network runs on the
    image resized by that factor and its heads come back at the image's size, the width head in
    image pixels, so callers see the same heads either way.
    """

    def __init__(
        self,
        model: torch.nn.Module,
        backend: str = "channels_last",
        device: str | torch.device = "cpu",
        example_hw: tuple[int, int] = (300, 300),
        input_scale: float = 1.0,
    ):
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
        if not 0 < input_scale <= 1:
            raise ValueError(f"input_scale must be in (0, 1], got {input_scale}")
        self.input_scale = float(input_scale)
        self.backend = backend
        if backend == "onnx" and device == "auto":
            device = "cpu"  # ONNX Runtime's CPU provider
        self.device = resolve_device(device) if isinstance(device, str) else device
        self.multiple = getattr(model, "multiple", 1)
        model = copy.deepcopy(model).eval().to(self.device)  # .to() works in place: never change the caller's network
        self._ort = None
        if backend == "fused":
            from .fast_ggcnn import fuse

            fused = fuse(model)
            if fused is None:  # not a GG-CNN: the plain fast path
                self.backend = backend = "channels_last"
            else:
                model = fused
        if backend == "channels_last":
            model = model.to(memory_format=torch.channels_last)
        elif backend == "bf16":
            model = model.to(dtype=torch.bfloat16, memory_format=torch.channels_last)
        elif backend == "torchscript":
            model = torchscript_module(model, example_hw, self.multiple, optimize=True)
        elif backend == "onnx":
            if self.device.type != "cpu":
                raise ValueError("the onnx backend runs on the CPU here; use --device cpu or another backend")
            self._ort = _onnx_session(model, example_hw, self.multiple)
        self.model = model

    def __call__(self, x) -> np.ndarray:
        x = torch.as_tensor(np.asarray(x, dtype=np.float32))
        if x.ndim == 2:
            x = x[None, None]
        elif x.ndim == 3:
            x = x[:, None]
        if self.input_scale == 1.0:
            return self._run(x)
        size = tuple(x.shape[-2:])
        small = torch.nn.functional.interpolate(x, scale_factor=self.input_scale, mode="area")
        heads = torch.nn.functional.interpolate(torch.from_numpy(self._run(small)), size=size, mode="bilinear", align_corners=False)
        heads[:, 3] /= self.input_scale  # the width head measures network pixels
        return heads.numpy()

    def _run(self, x: torch.Tensor) -> np.ndarray:
        x, (h, w) = pad_to_multiple(x, self.multiple)
        if self._ort is not None:
            heads = self._ort.run(None, {"depth": x.numpy()})
            return np.concatenate(heads, axis=1)[:, :, :h, :w]
        x = x.to(self.device)
        if self.backend in ("channels_last", "bf16"):
            x = x.contiguous(memory_format=torch.channels_last)
        if self.backend == "bf16":
            x = x.to(torch.bfloat16)
        with torch.inference_mode():
            if self.backend == "fused":
                return self.model.stacked(x)[:, :, :h, :w].cpu().numpy()
            heads = self.model(x)
            out = torch.cat([o.float() for o in heads], dim=1)[:, :, :h, :w]
        return out.cpu().numpy()


def torchscript_module(model: torch.nn.Module, example_hw=(300, 300), multiple: int = 12, optimize: bool = False):
    """The network traced and frozen (fp32). ``optimize`` adds torch.jit.optimize_for_inference (faster, in memory
    only: its oneDNN-specific graph does not survive torch.jit.save/load)."""
    model = model.eval()
    device = next(model.parameters()).device
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # torch.jit is deprecated upstream but still the frozen fp32 path
        h, w = (-(-d // multiple) * multiple for d in example_hw)
        frozen = torch.jit.freeze(torch.jit.trace(model, torch.zeros(1, 1, h, w, device=device)))
        return torch.jit.optimize_for_inference(frozen) if optimize else frozen


def export_onnx(model: torch.nn.Module, example_hw: tuple[int, int] = (300, 300), multiple: int = 12) -> bytes:
    """The fp32 network as ONNX bytes with dynamic batch, height and width."""
    try:
        import onnx  # noqa: F401  torch's exporter needs it
    except ImportError:
        raise RuntimeError("ONNX export needs the 'onnx' package: pip install 'onnx==1.23.2' -c <(echo 'numpy<2')") from None
    h, w = (-(-d // multiple) * multiple for d in example_hw)
    buf = io.BytesIO()
    cpu_model = copy.deepcopy(model).to("cpu").float().eval()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            cpu_model,
            (torch.zeros(1, 1, h, w),),
            buf,
            dynamo=False,
            input_names=["depth"],
            output_names=["quality", "cos", "sin", "width"] + (["room"] if getattr(cpu_model, "room_net", None) is not None else []),
            opset_version=17,
            dynamic_axes={"depth": {0: "batch", 2: "height", 3: "width"}},
        )
    return buf.getvalue()


def _onnx_session(model, example_hw, multiple):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = torch.get_num_threads()
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(export_onnx(model, example_hw, multiple), sess_options=opts, providers=["CPUExecutionProvider"])
