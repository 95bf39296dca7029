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
    json: str | None = None,
) -> tuple[dict[str, tuple[bytes, int]], str, list[str]]: ...
def scenario(*, duration: float | None = None, scenario: str | None = None) -> str: ...
def sweep(
    controllers: list[Any] | None = None,
    *,
    delays: str = "0,1,2,5,10,20ms",
    jitters: str = "0",
    losses: str = "0",
    misses: str = "0",
    seeds: int = 4,
    jitter_at: str = "1ms",
    margins: bool = True,
    delay_trace: str | None = None,
    duration: float | None = None,
    scenario: str | None = None,
    params: str | None = None,
    json: str | None = None,
) -> str: ...
