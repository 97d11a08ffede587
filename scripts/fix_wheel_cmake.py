"""Rewrite the build-machine paths baked into the ROS wheels' CMake files.

The ros-python-wheels packages export CMake config files that name
/opt/python/cp311-cp311/{include,lib/.../site-packages}; CMake refuses those
("includes non-existent path") when an interface package is built. Point them
at this venv's own include dir and site-packages. Safe to run repeatedly.
"""
from __future__ import annotations

import pathlib
import sys
import sysconfig

BUILD_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILD_PURELIB = "/opt/python/cp311-cp311/lib/python3.11/site-packages"


def main(venv: str) -> int:
    paths = sysconfig.get_paths()
    replacements = {BUILD_INCLUDE: paths["include"], BUILD_PURELIB: paths["purelib"]}
    changed = 0
    for cmake_file in pathlib.Path(venv, "share").rglob("*.cmake"):
        text = cmake_file.read_text(errors="surrogateescape")
        new = text
        for old, replacement in replacements.items():
            new = new.replace(old, replacement)
        if new != text:
            cmake_file.write_text(new, errors="surrogateescape")
            changed += 1
    print(f"[setup] patched {changed} CMake files of the ROS wheels")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else sys.prefix))
