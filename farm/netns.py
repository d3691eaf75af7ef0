"""Run a command in a private network namespace that has only the loopback interface (Linux).

Ray's servers listen on all interfaces even for a local cluster. Inside a user and
network namespace of its own (``unshare --user --map-root-user --net``, no privileges
needed where unprivileged user namespaces are enabled) the only interface is ``lo``,
so nothing the run starts can be reached from outside the machine::

    python -m bingrasp.farm.netns -- python -m bingrasp.farm run sim --address local ...

(``farm run --isolate-network`` does this for itself.)
"""

from __future__ import annotations

import fcntl
import os
import shutil
import socket
import struct
import sys

SIOCGIFFLAGS, SIOCSIFFLAGS, IFF_UP = 0x8913, 0x8914, 0x1


def wrap(argv: list[str]) -> list[str]:
    """``argv`` run inside a fresh loopback-only namespace (an argument list, no shell)."""
    unshare = shutil.which("unshare")
    if unshare is None or not sys.platform.startswith("linux"):
        from .errors import FarmError

        raise FarmError(
            "--isolate-network needs Linux and util-linux's unshare; leave the option out "
            "(a local Ray then listens on this machine's interfaces)"
        )
    return [unshare, "--user", "--map-root-user", "--net", "--", sys.executable, "-m", "bingrasp.farm.netns", "--", *argv]


def loopback_up() -> None:
    """Bring ``lo`` up (a new namespace starts with it down)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        request = struct.pack("16sH14s", b"lo", 0, b"")
        flags = struct.unpack("16sH14s", fcntl.ioctl(sock, SIOCGIFFLAGS, request))[1]
        fcntl.ioctl(sock, SIOCSIFFLAGS, struct.pack("16sH14s", b"lo", flags | IFF_UP, b""))


def interfaces() -> list[str]:
    """Names of the network interfaces this process sees."""
    with open("/proc/net/dev", encoding="ascii") as handle:
        return [line.split(":")[0].strip() for line in handle.readlines()[2:]]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--"]:
        argv = argv[1:]
    if not argv:
        print("usage: python -m bingrasp.farm.netns -- COMMAND [ARGS...]", file=sys.stderr)
        return 2
    if interfaces() != ["lo"]:  # checked before touching lo: never change the host's own network
        print(
            f"error: this process sees the interfaces {interfaces()}, expected only lo: run it through wrap() "
            "(unshare --user --map-root-user --net)",
            file=sys.stderr,
        )
        return 2
    loopback_up()
    os.execvp(argv[0], argv)
    return 127  # not reached


if __name__ == "__main__":
    sys.exit(main())
