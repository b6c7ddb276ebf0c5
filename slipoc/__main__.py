"""``python -m slipoc``: the same as the ``slipoc`` command."""

from .cli import main

raise SystemExit(main())
