"""``python -m imuchar_helpers.pipeline``: the build's command line (see :mod:`imuchar_helpers.pipeline.build`)."""

from imuchar_helpers.pipeline.build import main

raise SystemExit(main())
