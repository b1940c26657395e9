"""Input digests: the sha256 of what a chapter's result depends on, and the cache that keeps them cheap.

A chapter is rebuilt when the sha256 of its inputs (the CSV, the layout, the run's manifest entry, its
datasheets, the notebook and the helpers) changes; :class:`Digests` hashes a file only when its signature
(device, inode, size, mtime, ctime) changed since the last build.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path

from imuchar_helpers.io.manifest import Run, notebook_of
from imuchar_helpers.io.outputs import atomic_write_text, canonical_json
from imuchar_helpers.pipeline.paths import NOTEBOOKS, PACKAGE, helper_sources


class Digests:
    """sha256 of files, cached by (device, inode, size, mtime, ctime) so an unchanged file is not re-read.

    The ctime cannot be set by ``cp -p``, rsync or a restore, so a file replaced by other
    bytes with the same mtime still gets a new digest.
    """

    def __init__(self, cache_path: Path):
        self.cache_path = cache_path
        try:
            self.cache = json.loads(cache_path.read_text())
        except (OSError, ValueError):
            self.cache = {}
        self.used: dict = {}

    def of(self, path: Path) -> str:
        """The sha256 of ``path`` (a ROS 2 bag's folder: of its files), or why it cannot be read."""
        key = str(Path(path).absolute())
        try:
            st = os.stat(path)
        except OSError as exc:
            return f"unreadable:{exc.errno}"
        if stat.S_ISDIR(st.st_mode):  # a ROS 2 bag's folder: every file inside, by path and content
            from imuchar_helpers.io.cache import tree_sha256  # the readers behind it load only for a bag's folder

            return tree_sha256(path, file_digest=self.of)
        if not stat.S_ISREG(st.st_mode):
            return f"not-a-file:{stat.S_IFMT(st.st_mode)}"  # never read a FIFO or a device
        signature = [st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns]
        cached = self.cache.get(key)
        if cached and cached[:5] == signature:
            digest = cached[5]
        else:
            try:
                digest = _sha256(path)
            except OSError as exc:
                return f"unreadable:{exc.errno}"
        self.used[key] = signature + [digest]
        return digest

    def save(self) -> None:
        """Write the digests used to the cache file, if they changed."""
        if self.used != self.cache:
            atomic_write_text(self.cache_path, canonical_json(self.used))


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def _run_spec(run: Run) -> dict:
    # the lot is the fleet chapter's input
    spec = {k: v for k, v in run.__dict__.items() if k not in ("manifest", "lot")}
    return json.loads(canonical_json(spec))


def chapter_digest(run: Run, chapter: str, digests: Digests, helpers: str) -> str:
    """sha256 over everything a chapter's result depends on."""
    parts = {
        "chapter": chapter,
        "run": _run_spec(run),
        "csv": digests.of(run.csv),
        "layout": digests.of(run.layout),
        "datasheets": {name: digests.of(path) for name, path in sorted(run.datasheets.items())},
        "notebook": digests.of(NOTEBOOKS / f"{notebook_of(chapter)}.ipynb"),
        "helpers": helpers,
    }
    return hashlib.sha256(canonical_json(parts).encode()).hexdigest()


def helper_listing(digests: Digests) -> str:
    """One line per helper file of the package: its path inside the package and its digest."""
    return "".join(f"{p.relative_to(PACKAGE)}:{digests.of(p)}\n" for p in helper_sources())


def helpers_digest(digests: Digests) -> str:
    """The sha256 of :func:`helper_listing`: every chapter's digest includes it."""
    return hashlib.sha256(helper_listing(digests).encode()).hexdigest()
