from __future__ import annotations

import ast
from pathlib import Path

import armik.teleop


def test_every_reexported_name_imports() -> None:
    tree = ast.parse(Path(armik.teleop.__file__).read_text(encoding="utf-8"))
    names = [
        str(alias.asname)
        for node in tree.body
        if isinstance(node, ast.ImportFrom) and node.level
        for alias in node.names
    ]
    assert len(names) > 20
    for name in names:
        assert getattr(armik.teleop, name) is not None
