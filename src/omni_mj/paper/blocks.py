"""Generated blocks in hand-written pages: the README's headline, findings.md's map summary.

A page keeps its prose; between two marker comments a block is generated from the committed
numbers (``claims.json``, ``map.json``), so that a page and the numbers have one source.
"""

from __future__ import annotations

from pathlib import Path

from omni_mj.experiment import storage

__all__ = ["block_of", "update_block"]


def block_of(text: str, begin: str, end: str) -> str | None:
    """The block between ``begin`` and ``end`` in ``text``, markers included (None: absent)."""
    start, stop = text.find(begin), text.find(end)
    return text[start : stop + len(end)] if 0 <= start < stop else None


def update_block(path: Path, begin: str, end: str, block: str) -> bool:
    """Replace the block between ``begin`` and ``end`` (markers included) in ``path`` by
    ``block``; True if the file has the block (written only when it changed)."""
    if not path.is_file():
        return False
    text = path.read_text(encoding="utf-8")
    old = block_of(text, begin, end)
    if old is None:
        return False
    new = text.replace(old, block, 1)
    if new != text:
        with storage.atomic_path(path) as tmp:
            tmp.write_text(new, encoding="utf-8")
    return True
