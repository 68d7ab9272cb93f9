"""``python -m elmap_cvx.tasks run TASK.toml [--out DIR]`` or ``python -m elmap_cvx.tasks check TASK.toml``."""

import sys

from .commands import main

sys.exit(main())
