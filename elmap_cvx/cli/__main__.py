"""``python -m elmap_cvx.cli``: the same command as the ``elmap-cvx`` entry point."""

from elmap_cvx.cli import console_main

console_main()
