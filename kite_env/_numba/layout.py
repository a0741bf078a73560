"""Declarative layouts of the flat float vectors that cross modules: the plant's state, the
design's parameters, the loads, the flow's row, the env's per-kite state, episode parameters,
observation and info.

A :class:`Layout` is a table of fields ``(name, size, meaning)``; each field's offset follows from
the sizes before it, the vector's size from them all. The module that owns a layout binds each
offset to a module-level int, ``P_REFERENCE_AREA = PARAMETERS["reference_area"]``, the prefix and
the field's name in capitals, and calls :meth:`Layout.check_bound` so that no field goes without
its constant. Kernels index with those ints: ``@njit`` freezes a module-level int into the machine
code as a constant, exactly as a literal (a class attribute or a dict looked up inside a kernel it
would not). Because the offsets are compiled into kernels of other modules, every module defining
a layout mentions njit, so the cache guard (:mod:`kite_env._numba.cache`) stamps its source.
"""

from __future__ import annotations

from typing import NamedTuple


class Field(NamedTuple):
    name: str
    offset: int
    size: int
    meaning: str


class Layout:
    """Fields ``(name, size, meaning)`` packed one after the other into a flat vector."""

    def __init__(self, *fields: tuple[str, int, str]):
        self.fields: dict[str, Field] = {}
        offset = 0
        for name, size, meaning in fields:
            if name in self.fields:
                raise ValueError(f"layout: field {name!r} twice")
            if int(size) != size or size < 1:
                raise ValueError(f"layout: field {name!r} has size {size!r}; expected a positive int")
            self.fields[name] = Field(name, offset, int(size), meaning)
            offset += int(size)
        self.size = offset

    def __getitem__(self, name: str) -> int:
        """The offset of a field."""
        return self.fields[name].offset

    def slice(self, name: str) -> slice:
        """The entries of a field (for the Python side: kernels use the module-level ints)."""
        f = self.fields[name]
        return slice(f.offset, f.offset + f.size)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.fields)

    def check_bound(self, namespace: dict, prefix: str) -> None:
        """Raise unless ``namespace`` (a module's globals) binds ``prefix + NAME`` to each field's offset."""
        for f in self.fields.values():
            constant = prefix + f.name.upper()
            if namespace.get(constant) != f.offset:
                raise AssertionError(f"layout: {constant} should be {f.offset}, is {namespace.get(constant)!r}")

    def describe(self) -> str:
        """The table as text: offset, size, name, meaning (for docs and debugging)."""
        return "\n".join(f"{f.offset:4d} {f.size:3d}  {f.name:32s} {f.meaning}" for f in self.fields.values())
