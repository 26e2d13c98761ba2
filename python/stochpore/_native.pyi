"""Type stubs of the compiled module (rust/python/src/lib.rs)."""

from typing import Any, final

__all__ = [
    "NativeScene",
    "run",
    "pilot",
    "run_range",
    "merge",
    "checkpoint_info",
    "mlmc_start",
    "mlmc_batches",
    "mlmc_blocks",
    "mlmc_advance",
    "fingerprint",
    "sweep_points",
    "sweep_axis",
    "builtin_scenes",
    "builtin_scene_toml",
    "materials",
    "materials_table",
    "simd_level",
    "LEAF",
    "__version__",
]

__version__: str
LEAF: int

@final
class NativeScene:
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> NativeScene: ...
    @staticmethod
    def load(spec: str) -> NativeScene: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> NativeScene: ...
    @property
    def model(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_toml(self) -> str: ...
    def plan(
        self,
        paths: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
    ) -> dict[str, Any]: ...
    def describe(
        self,
        paths: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
    ) -> str: ...
    def __eq__(self, value: object, /) -> bool: ...

def run(
    scene: NativeScene,
    paths: int | None = None,
    seed: int | None = None,
    threads: int | None = None,
    chunk: int | None = None,
    progress: bool = True,
    checkpoint: str | None = None,
    checkpoint_every: float = 60.0,
    resume: bool = False,
    summary: str | None = None,
) -> dict[str, Any]: ...
def pilot(
    scene: NativeScene,
    paths: int | None = None,
    seed: int | None = None,
    chunk: int | None = None,
) -> bytes: ...
def run_range(
    scene: NativeScene,
    setup: bytes,
    first: int,
    count: int,
    paths: int | None = None,
    seed: int | None = None,
    chunk: int | None = None,
    threads: int | None = 1,
) -> bytes: ...
def merge(
    scene: NativeScene,
    setup: bytes,
    chunks: list[bytes],
    paths: int | None = None,
    seed: int | None = None,
    chunk: int | None = None,
) -> dict[str, Any]: ...
def checkpoint_info(path: str) -> dict[str, Any]: ...
def mlmc_start(scene: NativeScene, seed: int | None = None) -> bytes: ...
def mlmc_batches(
    scene: NativeScene, state: bytes, tasks: int, seed: int | None = None
) -> list[tuple[int, int, int]]: ...
def mlmc_blocks(
    scene: NativeScene,
    state: bytes,
    level: int,
    first: int,
    count: int,
    seed: int | None = None,
    threads: int | None = 1,
) -> bytes: ...
def mlmc_advance(
    scene: NativeScene, state: bytes, results: list[bytes], seed: int | None = None
) -> tuple[bytes, dict[str, Any] | None]: ...
def fingerprint(scene: NativeScene, seed: int | None = None) -> str: ...
def sweep_points(
    scene: NativeScene, axes: list[tuple[str, list[Any]]]
) -> list[tuple[list[int], dict[str, Any]]]: ...
def sweep_axis(spec: str) -> tuple[str, list[Any]]: ...
def builtin_scenes() -> list[tuple[str, str]]: ...
def builtin_scene_toml(name: str) -> str: ...
def materials() -> list[dict[str, Any]]: ...
def materials_table() -> str: ...
def simd_level() -> tuple[str, int]: ...
