"""Rewrite build-container paths in the venv's ROS CMake exports to this interpreter's.

The ROS 2 Jazzy wheels were built in a container; their exported CMake targets name
that container's Python include directory and numpy include directory, which CMake
rejects ("includes non-existent path"). This rewrites them, idempotently, in
``<venv>/share/*/cmake/*.cmake`` only. Usage: python fix_cmake_paths.py VENV
"""
from __future__ import annotations

import glob
import os
import re
import sys
import sysconfig

import numpy

CONTAINER_PY_INCLUDE = re.compile(r"/opt/python/cp\d+-cp\d+/include/python3\.\d+")
CONTAINER_NUMPY_INCLUDE = re.compile(
    r"/opt/python/cp\d+-cp\d+/lib/python3\.\d+/site-packages/numpy/(?:_core|core)/include"
)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: fix_cmake_paths.py VENV", file=sys.stderr)
        return 2
    venv = os.path.realpath(argv[1])
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in glob.glob(os.path.join(venv, "share", "*", "cmake", "*.cmake")):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        new = CONTAINER_NUMPY_INCLUDE.sub(np_include, text)
        new = CONTAINER_PY_INCLUDE.sub(py_include, new)
        if new != text:
            with open(path, "w", encoding="utf-8") as f:
                f.write(new)
            changed += 1
    print(f"fix_cmake_paths: {changed} file(s) rewritten (python include {py_include}, numpy {np_include})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
