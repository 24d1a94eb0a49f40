"""Where the bundled resources are: the MJCF models and the shipped experiment files.

The top-level ``models/`` and ``experiments/`` folders of the repository are the single source.
An installed wheel carries copies of them inside the package (``omni_mj/_data/``); a checkout
(editable install or ``PYTHONPATH=src``) reads the folders themselves. Both are found from this
module's location, never from the current directory. ``OMNI_MJ_MODELS`` overrides the models'
folder (a user's own robot variant), ``OMNI_MJ_EXPERIMENTS`` the experiments' (a user's own
copies of the shipped files: ``omni-mj reproduce`` then runs them).

The shipped experiments are also known by name (the file's stem): :func:`bundled` lists them with
their descriptions, :func:`find` turns a name or a path into a file, :func:`copy_bundled` copies
one to edit (``omni-mj run paper_a_exact``, ``omni-mj experiments``, ``omni-mj init``).
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import tomllib
from importlib import metadata, resources
from pathlib import Path
from typing import Literal

from omni_mj import __version__
from omni_mj.errors import ConfigError

__all__ = [
    "Bundled",
    "bundled",
    "checkout_root",
    "copy_bundled",
    "experiments_dir",
    "find",
    "models_dir",
    "scene_path",
    "version",
]

Kind = Literal["experiment", "sweep"]


def checkout_root() -> Path | None:
    """The repository this package runs from, or ``None`` for an installed wheel."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "models").is_dir():
        return root
    return None


def version() -> str:
    """omni_mj's installed version (``importlib.metadata``), else the source's ``__version__``
    (a source tree on ``PYTHONPATH`` that was never installed)."""
    try:
        return metadata.version("omni_mj")
    except metadata.PackageNotFoundError:
        return __version__


def _bundled(name: str) -> Path:
    data = Path(str(resources.files("omni_mj"))) / "_data" / name
    if data.is_dir():
        return data
    root = checkout_root()
    if root is not None:
        return root / name
    return data  # missing: the caller's "file not found" message names this path


def models_dir() -> Path:
    """The folder holding ``omni4/scene.xml`` (``OMNI_MJ_MODELS`` if set)."""
    override = os.environ.get("OMNI_MJ_MODELS")
    return Path(override) if override else _bundled("models")


def scene_path() -> Path:
    """The robot on a floor, with light and the ``home`` keyframe."""
    return models_dir() / "omni4" / "scene.xml"


def experiments_dir() -> Path:
    """The shipped experiment files (``*.toml``, sweeps under ``sweeps/``;
    ``OMNI_MJ_EXPERIMENTS`` if set)."""
    override = os.environ.get("OMNI_MJ_EXPERIMENTS")
    return Path(override) if override else _bundled("experiments")


@dataclasses.dataclass(frozen=True)
class Bundled:
    """A shipped experiment or sweep file: its name (the file's stem), kind, description, path."""

    name: str
    kind: Kind
    description: str
    path: Path


def _description(path: Path) -> str:
    """The file's ``description`` (``""`` if it has none or cannot be read)."""
    try:
        value = tomllib.loads(path.read_text(encoding="utf-8")).get("description", "")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return ""
    return value if isinstance(value, str) else ""


def bundled(kind: Kind | None = None) -> tuple[Bundled, ...]:
    """The shipped experiments (``experiments/*.toml``), then the sweeps
    (``experiments/sweeps/*.toml``), each sorted by name; only those of ``kind`` if given."""
    folders: dict[Kind, Path] = {
        "experiment": experiments_dir(),
        "sweep": experiments_dir() / "sweeps",
    }
    return tuple(
        Bundled(path.stem, k, _description(path), path)
        for k, folder in folders.items()
        if kind in (None, k)
        for path in sorted(folder.glob("*.toml"))
    )


def find(value: str | os.PathLike[str], kind: Kind = "experiment") -> Path:
    """An existing file ``value``, else the shipped file of that ``kind`` named ``value``.

    Raises:
        ConfigError: ``"no such file nor bundled experiment: 'x'; bundled experiments:
            paper_a_exact, paper_b_uncertain (omni-mj experiments describes them)"``.
    """
    path = Path(value)
    try:
        if path.exists():
            return path
    except OSError as exc:  # e.g. a name too long for the file system
        raise ConfigError(f"cannot read {value}: {exc.strerror}") from None
    names = {b.name: b.path for b in bundled(kind)}
    if str(value) in names:
        return names[str(value)]
    raise ConfigError(
        f"no such file nor bundled {kind}: {str(value)!r}; bundled {kind}s: "
        f"{', '.join(names) or 'none'} (omni-mj experiments describes them)"
    )


def _new_file(path: Path) -> Path:
    if path.exists() or path.is_symlink():
        raise ConfigError(f"{path} exists already; remove it or choose another folder")
    return path


def copy_bundled(name: str, folder: str | os.PathLike[str] = ".") -> list[Path]:
    """Copy the shipped experiment or sweep ``name`` into ``folder`` to edit; never overwrites.

    A sweep comes with its base experiment, its ``base = ...`` line pointing to the copy.

    Returns:
        The files written (the named one first).

    Raises:
        ConfigError: An unknown name (the message lists the names), or a file that exists.
    """
    found = {b.name: b for b in bundled()}
    if name not in found:
        raise ConfigError(
            f"no bundled experiment or sweep named {name!r}; names: {', '.join(found)}"
        )
    item, folder = found[name], Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{folder} is not a folder")
    target = _new_file(folder / item.path.name)
    text = item.path.read_text(encoding="utf-8")
    extra: list[tuple[Path, Path]] = []
    if item.kind == "sweep":
        base = tomllib.loads(text).get("base")
        if isinstance(base, str) and (item.path.parent / base).is_file():
            source = (item.path.parent / base).resolve()
            extra.append((source, _new_file(folder / source.name)))
            pattern = re.compile(r'^base\s*=\s*"[^"\n]*"', re.MULTILINE)
            text = pattern.sub(f'base = "{source.name}"', text, count=1)
    folder.mkdir(parents=True, exist_ok=True)
    target.write_text(text, encoding="utf-8")
    for source, copy in extra:
        shutil.copyfile(source, copy)
    return [target, *(copy for _, copy in extra)]
