"""A run's folder holds only what the run wrote (RUN_FILES) and appears whole or not at all: every
output is written into a staging folder beside it (same filesystem), which then takes its
place. An existing folder is replaced whole, so re-running a scenario into the same folder
leaves only the new results (no stale replay.html from an earlier run); a folder holding
anything else is refused before simulating, never deleted. A run that fails or is interrupted
(an exception, Ctrl-C) removes its staging folder and leaves the old folder as it was; only a
killed process can leave a hidden `.<name>.partial-*` folder beside the target.
"""

from __future__ import annotations

import os
import secrets
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

RUN_FILES = ("metrics.json", "timeseries.csv", "plots.png", "system.svg", "system.dot", "replay.html", "compare.png")
"""What a run may write into its folder (system.dot where Graphviz's dot is missing or fails)."""


class OutputFolderError(ValueError):
    """The output folder cannot be a run's: it is a file, cannot be made, or holds what a run does not write."""


def check_folder_can_be_made(out_dir: str | Path) -> None:
    """Raises OutputFolderError when out_dir exists and is not a folder, or folders cannot be
    made where it goes: beside it when it exists (a run's staging folder), else in its nearest
    existing ancestor, which must be a folder this process can make a folder in. That is tried
    (a hidden folder made and removed at once, nothing left): os.access says yes to root where
    mkdir still fails (/proc, a read-only filesystem)."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputFolderError(f"{out_dir} is not a folder: a file of that name is there")
    ancestor = out_dir.resolve().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputFolderError(f"{out_dir} cannot be made: {ancestor} is a file, not a folder")
    try:
        probe = ancestor / f".drake_srs-probe-{secrets.token_hex(4)}"
        probe.mkdir()
        probe.rmdir()
    except OSError as error:
        raise OutputFolderError(f"{out_dir} cannot be made: no folder can be made in {ancestor} "
                                f"({error.strerror or error})") from None


def check_output_folder(out_dir: str | Path) -> None:
    """Raises OutputFolderError unless out_dir is absent but can be made (a folder can be made
    in its nearest existing ancestor: check_folder_can_be_made), empty, or holds only a run's
    files (RUN_FILES): the folders a run may replace."""
    out_dir = Path(out_dir)
    check_folder_can_be_made(out_dir)
    if not out_dir.exists():
        return
    foreign = sorted(entry.name for entry in out_dir.iterdir() if entry.name not in RUN_FILES or not entry.is_file())
    if foreign:
        raise OutputFolderError(
            f"{out_dir} holds {', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}, which a run does not "
            f"write: a run replaces its whole folder, so choose another output folder or move those away")


@contextmanager
def replacing_folder(out_dir: str | Path) -> Iterator[Path]:
    """Yields a new empty staging folder beside out_dir; when the block ends normally the
    staging folder takes out_dir's place (an existing out_dir, checked by check_output_folder,
    is moved aside first and deleted after: two renames, out_dir is never half-written); when
    it raises, the staging folder is deleted and out_dir left as it was."""
    out_dir = Path(out_dir)
    target = out_dir.resolve()  # through a symbolic link, and never "." itself
    target.parent.mkdir(parents=True, exist_ok=True)
    token = secrets.token_hex(4)
    name = target.name.encode()[:200].decode(errors="ignore")  # room for the suffix in NAME_MAX (255)
    staging = target.with_name(f".{name}.partial-{token}")
    staging.mkdir()
    try:
        yield staging
        check_output_folder(target)
        if target.exists():
            old = target.with_name(f".{name}.old-{token}")
            os.replace(target, old)
            try:
                os.replace(staging, target)
            except BaseException:
                os.replace(old, target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
