# Type stubs of the native module (python/src/lib.rs); use the wrappers of slidewire/__init__.py.
from typing import Any

__version__: str

def laws() -> list[tuple[str, str]]: ...
def simulate(
    law: Any,
    *,
    duration: float | None = None,
    saturation: float | None = None,
    delay_samples: int = 0,
    scenario: str | None = None,
    params: str | None = None,
) -> tuple[dict[str, tuple[bytes, int]], str, list[str]]: ...
def scenario(*, duration: float | None = None, scenario: str | None = None) -> str: ...
