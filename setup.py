"""Build hook for the optional compiled kernels (everything else is in pyproject.toml):
``skelcli.model._fkc`` (FK) and ``skelcli.file._meshopt`` (EXT_meshopt_compression decoding).

``optional=True``: without a C compiler or Python headers the build is skipped and
skelcli uses its numpy/Python implementations (the same numbers to rounding, slower).
"""
import sys

from setuptools import Extension, setup

# -ffp-contract=off: no fused multiply-add contraction, so the kernel's sums are the same whichever
# compiler builds it. (They are not bit-equal to numpy, whose matmul goes through BLAS: the two
# agree to rounding, about 1e-14 relative.)
args = [] if sys.platform == "win32" else ["-O3", "-std=c99", "-ffp-contract=off"]
setup(ext_modules=[Extension("skelcli.model._fkc", ["skelcli/model/_fkc.c"], optional=True,
                             extra_compile_args=args),
                   Extension("skelcli.file._meshopt", ["skelcli/file/_meshopt.c"], optional=True,
                             extra_compile_args=args)])
