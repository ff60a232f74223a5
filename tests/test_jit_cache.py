"""numba's on-disk cache never serves a kernel compiled from older sources of the package.

numba checks a cached kernel against the file that defines it only; a
caller in one file keeps the machine code of a callee from another file
after that callee is edited. :mod:`passive3d.jit` stamps the package's
kernels with a digest of all its sources instead (registered when
:mod:`passive3d.jit` is imported). Shown on a two-file
package in a temporary directory, in fresh processes (as a user would
see it), with the cache beside the sources and in ``NUMBA_CACHE_DIR``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import passive3d
from passive3d.jit import PackageCacheLocator

SRC = Path(passive3d.__file__).resolve().parents[1]

CALLEE = '''import numba as nb

SCALE = {scale}


@nb.njit(cache=True)
def f(x):
    return x * SCALE
'''

CALLER = '''import numba as nb

from .a import f


@nb.njit(cache=True)
def g(x):
    return f(x) + 1.0
'''

PACKAGE = '''from pathlib import Path

from passive3d.jit import register_package

register_package(Path(__file__).parent)
'''

RUN = ("from pkg.b import g; from pkg.a import f; v = g(1.0); "
       "print(v, sum(g.stats.cache_hits.values()), type(g._cache._impl.locator).__name__)")


def _run(root: Path, cache_dir: Path | None) -> tuple[float, int, str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), str(SRC)]))
    env.pop("NUMBA_CACHE_DIR", None)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run([sys.executable, "-c", RUN], cwd=root, env=env, capture_output=True, text=True,
                         timeout=300, check=True).stdout.split()
    return float(out[0]), int(out[1]), out[2]


@pytest.mark.parametrize("in_tree", [True, False])
def test_editing_a_callee_in_another_file_recompiles_its_caller(tmp_path, in_tree):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(PACKAGE)
    (pkg / "a.py").write_text(CALLEE.format(scale="2.0"))
    (pkg / "b.py").write_text(CALLER)
    cache = None if in_tree else tmp_path / "numba-cache"
    value, hits, locator = _run(tmp_path, cache)
    assert (value, hits, locator) == (3.0, 0, "PackageCacheLocator")
    value, hits, _ = _run(tmp_path, cache)
    assert (value, hits) == (3.0, 1)  # unchanged sources: the caller comes from the cache
    (pkg / "a.py").write_text(CALLEE.format(scale="5.0"))
    value, hits, _ = _run(tmp_path, cache)
    assert (value, hits) == (6.0, 0)  # the caller was rebuilt with the new callee
    value, hits, _ = _run(tmp_path, cache)
    assert (value, hits) == (6.0, 1)


def test_the_package_kernels_use_the_package_locator():
    from passive3d import gridkernels
    from passive3d.design import backlayer_kernels, basrelief, poisson
    from passive3d.design.qp import admm_kernels
    from passive3d.render import hittable, kernels, lights
    from passive3d.slm import kernels as slm_kernels
    from passive3d.wave import kernels as wave_kernels

    for kernel in (gridkernels.bilinear, kernels.finish_pixel, lights.light_eval, kernels._DISPLAY[0],
                   hittable._differences, slm_kernels.wrap_quantise_linear, backlayer_kernels._k_back_slopes,
                   basrelief._assemble_back, poisson._k_divergence, admm_kernels._k_update,
                   *[getattr(wave_kernels, n) for n in dir(wave_kernels)
                     if hasattr(getattr(wave_kernels, n), "_cache")]):
        assert isinstance(kernel._cache._impl.locator, PackageCacheLocator)
