"""Named plug-ins: controllers, reference kinds, truth effects and sensor models register here
under the name a scenario uses for them (``controller.kind: ppfc``...)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

__all__ = ["Registry"]

_T = TypeVar("_T")


class Registry(Generic[_T]):
    """Classes by name, filled by :meth:`register` when their modules are imported.

    Args:
        what: what the entries are, for messages (``"controller kind"``).
        load: imports the modules that register entries; called before the first lookup.
    """

    def __init__(self, what: str, load: Callable[[], None] | None = None) -> None:
        self.what = what
        self._load = load
        self._items: dict[str, type[_T]] = {}

    def register(self, name: str) -> Callable[[type[_T]], type[_T]]:
        """Class decorator: register the class under ``name`` (once)."""

        def add(cls: type[_T]) -> type[_T]:
            if name in self._items:
                raise ValueError(f"{self.what} '{name}' registered twice")
            self._items[name] = cls
            return cls

        return add

    def entries(self) -> dict[str, type[_T]]:
        """Every entry, in registration order."""
        if self._load is not None:
            self._load()
            self._load = None  # once: the modules are imported (a lookup per world is cheap)
        return dict(self._items)

    def __getitem__(self, name: str) -> type[_T]:
        items = self.entries()
        if name not in items:
            raise KeyError(f"unknown {self.what} '{name}'; known: {sorted(items)}")
        return items[name]
