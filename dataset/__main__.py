"""``python -m bingrasp.dataset``: see dataset/cli.py."""

from .cli import main

raise SystemExit(main())
