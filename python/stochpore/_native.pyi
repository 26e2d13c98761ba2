"""Type stubs of the compiled module (rust/python/src/lib.rs)."""

from typing import Any, final

__all__ = [
    "NativeScene",
    "NativeFlowScene",
    "declares_flow",
    "run",
    "pilot",
    "run_range",
    "merge",
    "checkpoint_info",
    "fingerprint",
    "run_flow",
    "builtin_scenes",
    "builtin_scene_toml",
    "materials",
    "cli",
    "__version__",
]

__version__: str

@final
class NativeScene:
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> NativeScene: ...
    @staticmethod
    def load(spec: str) -> NativeScene: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> NativeScene: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_toml(self) -> str: ...
    def plan(
        self,
        paths: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
    ) -> dict[str, Any]: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class NativeFlowScene:
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> NativeFlowScene: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> NativeFlowScene: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_toml(self) -> str: ...
    def plan(
        self,
        paths: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
    ) -> dict[str, Any]: ...
    def __eq__(self, value: object, /) -> bool: ...

def declares_flow(text: str) -> bool: ...
def run_flow(
    scene: NativeFlowScene,
    paths: int | None = None,
    seed: int | None = None,
    threads: int | None = None,
    chunk: int | None = None,
    progress: bool = True,
) -> dict[str, Any]: ...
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
def fingerprint(scene: NativeScene, seed: int | None = None) -> str: ...
def builtin_scenes() -> list[tuple[str, str]]: ...
def builtin_scene_toml(name: str) -> str: ...
def materials() -> list[dict[str, Any]]: ...
def cli(argv: list[str]) -> int: ...
