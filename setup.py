"""Build hook for the optional compiled kernels (everything else is in pyproject.toml):
``skelcli._fkc`` (FK) and ``skelcli._meshopt`` (EXT_meshopt_compression decoding).

``optional=True``: without a C compiler or Python headers the build is skipped and
skelcli uses its numpy/Python implementations (same results, slower).
"""
import sys

from setuptools import Extension, setup

args = [] if sys.platform == "win32" else ["-O3", "-std=c99", "-ffp-contract=off"]  # no FMA: numpy-equal sums
setup(ext_modules=[Extension("skelcli._fkc", ["skelcli/_fkc.c"], optional=True,
                             extra_compile_args=args),
                   Extension("skelcli._meshopt", ["skelcli/_meshopt.c"], optional=True,
                             extra_compile_args=args)])
