"""Reading TOML config files with errors that name the file and the fix (stdlib only)."""

from __future__ import annotations

import tomllib
from pathlib import Path


def read_toml(path: str | Path, error: type[Exception] = ValueError) -> dict:
    """The parsed TOML file at ``path``; a missing or malformed file raises ``error`` naming it."""
    path = Path(path).expanduser()
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: config file not found; check the path or leave the option out for the defaults") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file; a config is UTF-8 TOML") from None
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML ({err})") from None
