"""Optional dependencies: import them with a message that says which extra installs them."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["require"]

#: The extra of shaketable-sysid that installs each optional module.
EXTRAS = {"pyarrow": "parallel", "dask": "parallel", "distributed": "parallel", "torch": "lstm"}


def require(module: str, what: str) -> ModuleType:
    """Import ``module``, or raise ``ImportError`` naming ``what`` needs it and how to get it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        extra = EXTRAS.get(module)
        how = f"pip install 'shaketable-sysid[{extra}]'" if extra else f"pip install {module}"
        raise ImportError(f"{what} needs {module}, which is not installed: {how}") from None
