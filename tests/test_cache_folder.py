"""Running the toolkit writes nothing into its installed tree: numba's cache is the user's.

numba's ``cache=True`` would write its compiled kernels into ``__pycache__`` beside the
source; :mod:`sysid._cache` points it at ``<user cache>/shaketable-sysid/numba``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sysid._cache import cache_folder

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sysid", "estimators", "plants")


def _files() -> set[Path]:
    return {p for package in PACKAGES for p in (ROOT / package).rglob("*") if p.is_file()}


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="the cache folder's rule checked on POSIX")
def test_compiling_the_kernels_writes_only_into_the_users_cache_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(HOME=str(tmp_path), XDG_CACHE_HOME=str(tmp_path / "cache"),
               PYTHONDONTWRITEBYTECODE="1")  # fmt: skip
    code = textwrap.dedent("""
        import warnings
        import numpy as np
        warnings.simplefilter("ignore")
        from estimators import ARX, N4SID, RLS
        from sysid import IOData
        rng = np.random.default_rng(0)
        u = rng.standard_normal((400, 2))
        data = IOData(u=u, y=np.cumsum(u, axis=0) * 0.01, dt=0.01)
        for est in (ARX(2, 2, 1), RLS(2, 2, 1), N4SID(order=2, horizon=5)):
            est.fit(data).predict(data, horizon=1)
        import numba
        print(numba.config.CACHE_DIR)
    """)
    before = _files()
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, text=True,
                         capture_output=True, timeout=600, check=True)  # fmt: skip
    assert not (_files() - before), sorted(str(p) for p in _files() - before)[:10]
    expected = tmp_path / "cache" / "shaketable-sysid" / "numba"
    assert out.stdout.strip() == str(expected)
    assert list(expected.rglob("*.nbi")), "no kernel was cached in the user's cache folder"


def test_an_explicit_numba_cache_dir_is_kept(monkeypatch, tmp_path):
    import numba

    from sysid._cache import use_user_cache

    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)  # restored after
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert use_user_cache() == str(tmp_path)
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if sys.platform.startswith("linux"):
        assert cache_folder() == tmp_path / "xdg" / "shaketable-sysid"
