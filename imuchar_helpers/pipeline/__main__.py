"""``python -m imuchar_helpers.pipeline``: the build's command line (see :mod:`imuchar_helpers.pipeline.cli`)."""

from imuchar_helpers.pipeline.cli import main

raise SystemExit(main())
