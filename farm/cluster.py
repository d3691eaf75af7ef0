"""Connecting to Ray: a local cluster for the run, this machine's cluster, or one by address.

``--address local`` (default) starts a private Ray for the run with the given CPUs and
GPUs (logical counts: Ray schedules by them), no dashboard, on the node address
127.0.0.1, and stops it at the end. Ray's own servers still listen on every interface
of the machine; ``--isolate-network`` (netns.py) runs the whole run in a network
namespace that has only the loopback interface. ``auto`` joins the cluster this
machine belongs to (``ray start``, a Ray Job, a KubeRay pod); ``HOST:PORT`` or
``ray://HOST:PORT`` names one.
"""

from __future__ import annotations

import contextlib
import os
import re
from dataclasses import dataclass

from .errors import FarmError

ADDRESS_RE = re.compile(r"^(ray://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")
INSTALL_HINT = "Ray is not installed: pip install 'bingrasp[farm]' (Ray Core, pinned in constraints/py311.txt)"


@dataclass(frozen=True)
class ClusterOptions:
    address: str = "local"  # local | auto | HOST:PORT | ray://HOST:PORT
    num_cpus: int | None = None  # local only: logical CPUs (default: all cores)
    num_gpus: int | None = None  # local only: logical GPUs (default: what Ray detects)

    def validate(self) -> None:
        if self.address not in ("local", "auto") and not ADDRESS_RE.match(self.address):
            raise FarmError(
                f"--address {self.address!r}: use local (a Ray for this run), auto (the cluster of this machine) "
                "or HOST:PORT / ray://HOST:PORT"
            )
        for name, value in (("--num-cpus", self.num_cpus), ("--num-gpus", self.num_gpus)):
            if value is not None and value < 0:
                raise FarmError(f"{name} {value}: must be >= 0")
            if value is not None and self.address != "local":
                raise FarmError(f"{name}: only with --address local (a cluster's nodes declare their own resources)")
        if self.num_cpus == 0:
            raise FarmError("--num-cpus 0: a local cluster needs at least one CPU")


def import_ray():
    """The ray module, or a FarmError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise FarmError(INSTALL_HINT) from None
    return ray


@contextlib.contextmanager
def connect(options: ClusterOptions):
    """Connect (or start a local cluster), yield the ray module, disconnect (and stop it) at the end."""
    options.validate()
    ray = import_ray()
    if ray.is_initialized():
        raise FarmError("Ray is already initialised in this process; run the farm command in its own process")
    if options.address == "local":
        env_before = os.environ.get("RAY_USAGE_STATS_ENABLED")
        os.environ["RAY_USAGE_STATS_ENABLED"] = "0"  # read by ray.init; restored below
        try:
            ray.init(
                num_cpus=options.num_cpus,
                num_gpus=options.num_gpus,
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                log_to_driver=False,
                logging_level="WARNING",
            )
        finally:
            if env_before is None:
                os.environ.pop("RAY_USAGE_STATS_ENABLED", None)
            else:
                os.environ["RAY_USAGE_STATS_ENABLED"] = env_before
    else:
        try:
            ray.init(address=options.address, log_to_driver=False, logging_level="WARNING")
        except (ConnectionError, RuntimeError) as err:
            raise FarmError(
                f"--address {options.address}: cannot connect to Ray ({err}); start the cluster (ray start --head) or use --address local"
            ) from None
    try:
        yield ray
    finally:
        ray.shutdown()


def cluster_summary(ray) -> str:
    """One line: CPUs and GPUs the cluster offers (logical)."""
    res = ray.cluster_resources()
    return f"{int(res.get('CPU', 0))} CPU, {int(res.get('GPU', 0))} GPU, {len(ray.nodes())} node(s)"
