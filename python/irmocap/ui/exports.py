"""Where the studio's RAW exports go, and the name that never overwrites an earlier export.

A replayed take's exports belong with the take: ``<session folder>/exports/``, as a mocap studio
keeps a trial's outputs beside it. A live source has no folder of its own: ``exports/`` in the
studio's folder (``--workdir``, else the folder `irmocap ui` was started in). ``irmocap ui
--exports DIR`` names the folder for either. The page names only a file inside it, and the full
path written is what the page shows.
"""

from __future__ import annotations

from pathlib import Path

EXPORTS_SUBFOLDER = "exports"


def exports_folder(exports_dir: Path | None, replay_folder: Path | None, workdir: Path) -> Path:
    """The folder the RAW exports go to (absolute; created by the first export)."""
    if exports_dir is not None:
        folder = Path(exports_dir)
    elif replay_folder is not None:
        folder = Path(replay_folder) / EXPORTS_SUBFOLDER
    else:
        folder = Path(workdir) / EXPORTS_SUBFOLDER
    folder = folder.expanduser().resolve()
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"the exports folder {folder} is a file: give --exports a folder")
    return folder


def free_path(path: Path) -> Path:
    """`path` if no file has that name yet, else the first free of <stem>-2<suffix>, <stem>-3<suffix>, ...
    in the same folder: an export never replaces an earlier one."""
    if not path.exists() and not path.is_symlink():
        return path
    number = 2
    while True:
        candidate = path.with_name(f"{path.stem}-{number}{path.suffix}")
        if not candidate.exists() and not candidate.is_symlink():
            return candidate
        number += 1
