# Type stubs of the native module (python/src/lib.rs); use the wrappers of slidewire/__init__.py.
from typing import Any

__version__: str
__source_hash__: str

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
    rrd: str | None = None,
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

# What the Python controller agent (slidewire/controller.py) takes from the cores
# (python/src/agent.rs).
Pair = tuple[float, float]

class RunPlan:
    """A plant's run description (an encoded RunInfo), checked as the Rust controller checks it."""

    run_id: int
    samples: int
    period_s: float
    mode: str
    torque_limit_nm: float | None
    scenario_toml: str
    def __init__(self, payload: bytes, robot: str) -> None: ...
    def reference(self, t_s: float) -> tuple[Pair, Pair, Pair]: ...

class Sequence:
    """A numbered stream's loss count (PROTOCOL.md, "Counters"), from the first index received."""

    lost: int
    def __init__(self) -> None: ...
    def see(self, k: int) -> str: ...
    def close(self) -> int: ...

def check_state(
    robot: str,
    period_s: float,
    *,
    run_id: int,
    k: int,
    t_s: float,
    q: list[float] | Pair,
    qdot: list[float] | Pair,
    tau_prev: list[float] | Pair,
) -> str | None: ...
def check_motion(
    prev_q: list[float] | Pair,
    prev_qdot: list[float] | Pair,
    q: list[float] | Pair,
    qdot: list[float] | Pair,
    dt_s: float,
) -> str | None: ...
class UnservableScenario(ValueError): ...

def is_signal_name(name: str) -> bool: ...
def load_auth_key(path: str) -> bytes: ...
def keys(prefix: str, robot: str, controller_id: int) -> list[tuple[str, str]]: ...
def controller_id_of(key: str) -> int | None: ...
