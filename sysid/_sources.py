"""The source files of the toolkit and of the packages that plug into it.

One list for the two digests of "the code": the main job's record of what
it last wrote (:func:`sysid.reproduce.run`, by name, size and time: cheap)
and the code version a results store keeps with every run it stores
(:func:`sysid.study.integrity.code_version`, by content).
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Iterable, Iterator

from sysid.registry import ESTIMATORS, PLANTS, REPORTS

__all__ = ["code_packages", "source_files"]


def code_packages() -> list[str]:
    """``sysid`` and the top-level package of every registered estimator, plant and report."""
    packages = {"sysid"}
    for registry in (ESTIMATORS, PLANTS, REPORTS):
        for name in registry.available():
            provider = registry.provider(name)
            if provider != "runtime":
                packages.add(provider.split(":", 1)[0].split(".", 1)[0])
    return sorted(packages)


def source_files(packages: Iterable[str]) -> Iterator[tuple[str, str]]:
    """``(package/relative path, absolute path)`` of every file of ``packages``, sorted
    (compiled caches left out)."""
    for package in sorted(packages):
        spec = importlib.util.find_spec(package)
        roots = list(spec.submodule_search_locations or []) if spec else []
        if spec is not None and not roots and spec.origin:
            roots = [spec.origin]
        for root in roots:
            if os.path.isfile(root):
                yield f"{package}/{os.path.basename(root)}", root
                continue
            for folder, dirs, files in sorted(os.walk(root)):
                dirs[:] = sorted(d for d in dirs if d != "__pycache__")
                for f in sorted(files):
                    if f.endswith((".pyc", ".nbi", ".nbc")):
                        continue
                    path = os.path.join(folder, f)
                    yield f"{package}/{os.path.relpath(path, root)}", path
