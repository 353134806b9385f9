"""Packaging: every package folder is shipped, config files are found, public names import."""

from __future__ import annotations

import tomllib
from pathlib import Path

import armik.kinematics

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_listed_in_pyproject():
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = set()
    for base, name in (("armik", "armik"), ("hardware", "armik_hardware")):
        for init in (ROOT / base).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT / base)
            found.add(".".join([name, *relative.parts]))
    found.add("armik_config")
    assert found == listed


def test_shipped_config_files_are_found_from_the_package():
    from armik.config import load_body, shipped_config_path

    assert shipped_config_path("body.toml").is_file()
    assert load_body().body.upper_arm_m == 0.30


def test_public_names_import():
    for name in (
        armik.kinematics.__all__ if hasattr(armik.kinematics, "__all__") else dir(armik.kinematics)
    ):
        if not name.startswith("_"):
            assert getattr(armik.kinematics, name) is not None
    from armik.kinematics import HandTarget, WangParameters, solve  # noqa: F401
