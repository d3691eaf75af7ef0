"""``python -m bingrasp``: the built-in end-to-end demo (see README)."""

from .demo import main

raise SystemExit(main())
