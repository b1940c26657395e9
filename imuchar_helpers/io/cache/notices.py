"""What the cache says on the build's terminal while it converts (one line, and progress on long conversions)."""

from __future__ import annotations

import os
import sys

from imuchar_helpers import progress

#: Conversions taking longer than this print one line (and a progress line every 10 s when chunked).
PROGRESS_AFTER_S = 2.0


def say(message: str) -> None:
    """One line for the build's terminal: through the progress file inside a chapter's kernel, else stderr."""
    if os.environ.get(progress.PROGRESS_ENV):
        progress.say(message)
        return
    sys.stderr.write(message + "\n")
    sys.stderr.flush()
