"""``python -m nhwmm``: the command line (see :mod:`nhwmm.cli`)."""

from .cli import main

raise SystemExit(main())
