#!/usr/bin/env python3
"""Repair the CMake exports of the ROS 2 interface wheels inside this venv only.

The PyPI interface wheels (std_msgs, geometry_msgs, ...) export CMake targets that name the wheel
builder's paths, ``/opt/python/cp3XX-cp3XX/include/python3.XX`` and
``/opt/python/cp3XX-cp3XX/lib/python3.XX/site-packages/numpy/_core/include``. CMake then refuses to
build any package that depends on them ("includes non-existent path"). This script rewrites those
two paths, in the ``share/*/cmake/*.cmake`` files of the running interpreter's prefix (the venv), to
this interpreter's Python include directory and this venv's numpy include directory.

Idempotent: a second run finds nothing to change. Touches nothing outside ``sys.prefix``.
"""

import pathlib
import re
import sys
import sysconfig

import numpy


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    if prefix == pathlib.Path(sys.base_prefix):
        print(
            "fix_ros_wheel_cmake: refusing to edit a non-venv interpreter prefix", sys.prefix, file=sys.stderr
        )
        return 2
    python_include = sysconfig.get_paths()["include"]
    numpy_include = numpy.get_include()
    builder_python = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
    builder_numpy = re.compile(
        r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include"
    )
    changed = 0
    for path in sorted(prefix.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        new = builder_numpy.sub(numpy_include, text)
        new = builder_python.sub(python_include, new)
        if new != text:
            path.write_text(new)
            changed += 1
    print(
        f"fix_ros_wheel_cmake: {changed} CMake export file(s) repointed to {python_include} "
        f"and {numpy_include}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
