"""Checkpoints: a run's state on disk, read back without executing anything the file says.

A component that can be continued is ``Stateful``: ``state_dict()`` gives the attributes named in
its ``STATE`` (what changes while it runs; its settings come from the run's config again) and
``load_state_dict`` puts them back, into nested ``Stateful`` attributes in place (a map's optimiser
keeps the tensors its network holds).

The file is one ``torch.save`` of plain dicts, lists, strings, numbers and tensors, read with
``torch.load(weights_only=True)``. Richer values are encoded into that vocabulary: numpy arrays as
their bytes, dtype and shape; tuples, deques, sets, ``array.array`` and dicts with other keys than
strings, tagged; dataclasses and ``Stateful`` objects by class name and fields, rebuilt only when the
class is giga's own or one a plugin named with ``allow_module``; random generators by their state.
"""

from __future__ import annotations

import array
import dataclasses
import importlib
import json
import random
import shutil
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from giga.atomic import replacing
from giga.errors import GigaError

CHECKPOINT = "checkpoint.pt"  # in the run folder
_KIND = "__giga__"
_ALLOWED_MODULES = {"giga"}  # classes are rebuilt only from these packages
SMALL_ARRAY_BYTES = 1 << 16  # arrays below this share one buffer (``_Arena``)
_NUMPY_GENERATORS = {"PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64"}


@dataclasses.dataclass(frozen=True)
class CheckpointPlan:
    """Where and how often a run saves its state; ``meta`` is kept beside it (the run's config)."""

    path: Path
    every_keyframes: int
    meta: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.every_keyframes < 1:
            raise ValueError("a checkpoint plan needs every_keyframes >= 1")


class CheckpointError(GigaError):
    """A checkpoint cannot be written or read back."""


class Stateful:
    """Saved in a checkpoint through the attributes named in ``STATE``; ``TRANSIENT`` names those
    that change as it runs but are deliberately not saved (caches, what the caller hands in again)."""

    STATE: tuple[str, ...] = ()
    TRANSIENT: tuple[str, ...] = ()
    APPENDED: tuple[str, ...] = ()  # lists in STATE whose items, once added, never change

    def state_dict(self) -> dict[str, Any]:
        return {name: Appended(getattr(self, name)) if name in self.APPENDED else getattr(self, name)
                for name in self.STATE}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        missing = [name for name in self.STATE if name not in state]
        if missing:
            raise CheckpointError(f"{type(self).__name__}: the checkpoint lacks {missing} (written by another "
                                  "version of giga?): start a new run")
        for name in self.STATE:
            value, current = state[name], getattr(self, name, None)
            if isinstance(current, Stateful) and type(value) is type(current):
                current.load_state_dict(value.state_dict())
            elif isinstance(current, Stateful) and isinstance(value, dict):  # saved as its state dict
                current.load_state_dict(value)
            elif _is_tensor(current) and _is_tensor(value):
                setattr(self, name, value.to(current.device))
            else:
                setattr(self, name, value)


def allow_module(package: str) -> None:
    """Let checkpoints rebuild the dataclasses and ``Stateful`` classes of ``package`` (a plugin's)."""
    _ALLOWED_MODULES.add(package)


class Appended:
    """A list whose items, once added, never change: a checkpoint writer saves only the new ones."""

    def __init__(self, items: list):
        self.items = items


class CheckpointWriter:
    """A run's checkpoints at ``path``, each one whole or not at all, with the new items of its
    ``Appended`` lists in one part file in ``parts_folder(path)``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.parts = parts_folder(self.path)
        self._lists: dict[str, tuple[int, list[str]]] = {}  # where -> (items saved, the part files holding them)
        numbers = [int(p.stem) for p in self.parts.glob("*.pt") if p.stem.isdigit()] if self.parts.is_dir() else []
        self._next_part = max(numbers, default=0) + 1  # a resumed run's parts follow the old ones

    def save(self, tree: Any) -> None:
        import torch

        ledger = _Ledger(self._lists, f"{self._next_part:06d}.pt")
        encoded = encode(tree, ledger)
        if ledger.new:
            self.parts.mkdir(parents=True, exist_ok=True)
            with replacing(self.parts / ledger.part) as tmp:
                torch.save(encode(ledger.new), tmp)
            self._next_part += 1
        with replacing(self.path) as tmp:
            torch.save(encoded, tmp)
        self._lists = ledger.lists
        named = {part for _, parts in self._lists.values() for part in parts}
        for stale in self.parts.glob("*.pt") if self.parts.is_dir() else ():
            if stale.name not in named:
                stale.unlink(missing_ok=True)


def parts_folder(path: str | Path) -> Path:
    """Where the checkpoint at ``path`` keeps the items of its appended lists."""
    return Path(path).with_suffix(".parts")


def remove_checkpoint(path: str | Path) -> None:
    """Delete the checkpoint at ``path`` and its part files (a run that completed)."""
    Path(path).unlink(missing_ok=True)
    shutil.rmtree(parts_folder(path), ignore_errors=True)


def save_checkpoint(path: str | Path, tree: Any) -> None:
    """Write ``tree`` to ``path`` whole or not at all (a run keeps one ``CheckpointWriter`` instead)."""
    CheckpointWriter(path).save(tree)


def load_checkpoint(path: str | Path) -> Any:
    raw = _load(path, "checkpoint")
    folder = parts_folder(path)
    return decode(raw, lambda name: decode(_load(folder / name, "checkpoint part")))


def _load(path: Path, what: str) -> dict:
    import torch

    if not Path(path).is_file():
        raise CheckpointError(f"{path} is missing (the {what} was deleted or moved): start a new run")
    try:
        raw = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # a cut or foreign file: torch says why in its own words
        raise CheckpointError(f"{path} is not a readable giga {what} ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else ''}): start a new run") from None
    if not _is_encoded(raw):
        raise CheckpointError(f"{path} is not a {what} of this version of giga: start a new run")
    return raw


class _Ledger:
    """What one checkpoint adds to the appended lists: the new items by where they lie in the tree,
    for the part file ``part``, and each list's part files once it is written."""

    def __init__(self, lists: dict[str, tuple[int, list[str]]], part: str):
        self.part, self.new, self.lists, self._before = part, {}, {}, lists

    def add(self, where: str, items: list) -> list[str]:
        """The part files of ``items`` once this checkpoint is written."""
        saved, parts = self._before.get(where, (0, []))
        if saved > len(items):  # a list that shrank is not the one saved: saved whole again
            saved, parts = 0, []
        if saved < len(items):
            self.new[where] = items[saved:]
            parts = [*parts, self.part]
        self.lists[where] = (len(items), parts)
        return parts


# -- encoding ---------------------------------------------------------------------------------------
def encode(tree: Any, ledger: _Ledger | None = None) -> dict:
    """``tree`` in the vocabulary ``torch.load(weights_only=True)`` reads: the encoded tree, and the
    bytes of its small arrays in one tensor. With a ``ledger``, appended lists are left to their part
    files; without, saved whole."""
    arena = _Arena(ledger)
    tree = _encode(tree, arena, "state")
    return {"tree": tree, "arena": arena.tensor(), "arrays": arena.table()}


def decode(raw: Any, part: Callable[[str], dict] | None = None) -> Any:
    """The tree ``encode`` encoded; ``part(name)`` reads the decoded part file ``name``."""
    if not _is_encoded(raw):
        raise CheckpointError("not a checkpoint of this version of giga")
    return _decode(raw["tree"], _Stored(raw["arena"].numpy(), json.loads(raw["arrays"]), part))


def _is_encoded(raw: Any) -> bool:
    return isinstance(raw, dict) and raw.keys() == {"tree", "arena", "arrays"}


def _encode(value: Any, arena: _Arena, where: str) -> Any:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.ndarray):
        return _array(value, arena, where)
    if isinstance(value, np.generic):
        return {_KIND: "scalar", "array": _array(np.asarray(value), arena, where)}
    if _is_tensor(value):
        # A small view of a large buffer would save the whole buffer; one that covers most of it (a
        # map's rows with their spare rows) is saved as it is, as a copy would add its size to memory.
        value = value.detach().cpu()
        return value.clone() if 2 * value.nbytes < value.untyped_storage().nbytes() else value
    if isinstance(value, Appended):
        if arena.ledger is None:
            return _encode(list(value.items), arena, where)
        return {_KIND: "appended", "n": len(value.items), "parts": arena.ledger.add(where, value.items),
                "where": where}
    if isinstance(value, list):
        text = _exact_json(value)
        if text is not None:  # one string instead of an object per item (a long run's per-frame figures)
            return {_KIND: "json", "text": text}
        return [_encode(v, arena, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, tuple):
        return {_KIND: "tuple", "items": [_encode(v, arena, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, deque):
        return {_KIND: "deque", "items": [_encode(v, arena, where) for v in value], "maxlen": value.maxlen}
    if isinstance(value, (set, frozenset)):
        return {_KIND: "set", "items": [_encode(v, arena, where) for v in sorted(value, key=repr)]}
    if isinstance(value, dict):
        if all(isinstance(k, str) and k != _KIND for k in value):
            return {k: _encode(v, arena, f"{where}.{k}") for k, v in value.items()}
        pairs = [[k, v] for k, v in value.items()]
        text = _exact_json(pairs)
        if text is not None:  # plain keys and values (a keyframe id -> flag per keyframe): one string
            return {_KIND: "json_dict", "text": text}
        return {_KIND: "dict", "items": [[_encode(k, arena, where), _encode(v, arena, f"{where}[{k!r}]")]
                                         for k, v in value.items()]}
    if isinstance(value, array.array):
        return {_KIND: "array.array", "typecode": value.typecode,
                "data": _array(np.frombuffer(value.tobytes(), np.uint8), arena, where)}
    if isinstance(value, Path):
        return {_KIND: "path", "path": str(value)}
    if isinstance(value, random.Random):
        return {_KIND: "random", "state": _encode(value.getstate(), arena, where)}
    if isinstance(value, np.random.Generator):
        return {_KIND: "numpy_generator", "state": _encode(value.bit_generator.state, arena, where)}
    if type(value).__name__ == "Generator" and type(value).__module__.startswith("torch"):
        return {_KIND: "torch_generator", "state": value.get_state(), "device": str(value.device)}
    if isinstance(value, Stateful):
        return {_KIND: "object", "class": _name(type(value)), "state": _encode(value.state_dict(), arena, where)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {_KIND: "dataclass", "class": _name(type(value)),
                "fields": {f.name: _encode(getattr(value, f.name), arena, f"{where}.{f.name}")
                           for f in dataclasses.fields(value)}}
    raise CheckpointError(f"{where}: a {type(value).__module__}.{type(value).__qualname__} cannot be saved in a "
                          "checkpoint (make it Stateful, or leave it out of its owner's STATE)")


def _array(a: np.ndarray, arena: _Arena, where: str):
    import torch

    if a.dtype.hasobject:
        raise CheckpointError(f"{where}: an array of Python objects cannot be saved in a checkpoint")
    flat = np.ascontiguousarray(a).reshape(-1).view(np.uint8)
    if flat.nbytes < SMALL_ARRAY_BYTES:
        return {_KIND: "a", "i": arena.add(flat.tobytes(), a.dtype.str, a.shape)}
    data = torch.from_numpy(flat if flat.flags.writeable else flat.copy())  # the array's own memory: no copy
    return {_KIND: "ndarray", "dtype": a.dtype.str, "shape": list(a.shape), "data": data}


class _Arena:
    """A checkpoint's small arrays: their bytes in one tensor and a table of where each lies (a
    tensor, or even a dict of fields, per array costs memory and time in ``torch.save``, and a long
    run holds tens of thousands)."""

    def __init__(self, ledger: _Ledger | None = None):
        self.ledger = ledger  # a run's checkpoint: where the appended lists' new items go
        self._bytes = bytearray()
        self._table: list[tuple[str, list[int], int, int]] = []  # dtype, shape, offset, bytes

    def add(self, raw: bytes, dtype: str, shape: tuple[int, ...]) -> int:
        self._table.append((dtype, list(shape), len(self._bytes), len(raw)))
        self._bytes += raw
        return len(self._table) - 1

    def tensor(self):
        import torch

        return torch.frombuffer(self._bytes, dtype=torch.uint8) if self._bytes else torch.zeros(0, dtype=torch.uint8)

    def table(self) -> str:
        return json.dumps(self._table)


class _Stored:
    """The small arrays of a checkpoint being read, and its part files (each read once)."""

    def __init__(self, data: np.ndarray, table: list, part: Callable[[str], dict] | None):
        self._data, self._table, self._read, self._parts = data, table, part, {}

    def appended(self, node: dict) -> list:
        if self._read is None:
            raise CheckpointError("the checkpoint's lists are in part files, and none was given to read")
        items = []
        for name in node["parts"]:
            if name not in self._parts:
                self._parts[name] = self._read(name)
            items += self._parts[name].get(node["where"], [])
        if len(items) != node["n"]:
            raise CheckpointError(f"the checkpoint's part files hold {len(items)} items of {node['where']}, "
                                  f"not {node['n']} (files of another run?): start a new run")
        return items

    def array(self, i: int) -> np.ndarray:
        dtype, shape, offset, size = self._table[i]
        return self._data[offset:offset + size].copy().view(dtype).reshape(shape)  # the copy is aligned


def _exact_json(value: list) -> str | None:
    """``value`` as JSON when reading that back gives exactly ``value`` (plain numbers, strings, lists,
    dicts with string keys; no NaN, tuple or array), else None."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        return None
    return text if json.loads(text) == value else None


def _name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _is_tensor(value: Any) -> bool:
    return type(value).__module__.startswith("torch") and hasattr(value, "detach") and hasattr(value, "device")


# -- decoding ---------------------------------------------------------------------------------------
def _decode(value: Any, arena: _Stored) -> Any:
    if isinstance(value, list):
        return [_decode(v, arena) for v in value]
    if not isinstance(value, dict):
        return value
    kind = value.get(_KIND)
    if kind is None:
        return {k: _decode(v, arena) for k, v in value.items()}
    if kind == "a":
        return arena.array(value["i"])
    if kind == "appended":
        return arena.appended(value)
    if kind == "ndarray":
        return value["data"].numpy().copy().view(value["dtype"]).reshape(value["shape"])
    if kind == "json":
        return json.loads(value["text"])
    if kind == "scalar":
        return _decode(value["array"], arena)[()]
    if kind == "tuple":
        return tuple(_decode(v, arena) for v in value["items"])
    if kind == "deque":
        return deque((_decode(v, arena) for v in value["items"]), maxlen=value["maxlen"])
    if kind == "set":
        return {_decode(v, arena) for v in value["items"]}
    if kind == "json_dict":
        return {k: v for k, v in json.loads(value["text"])}
    if kind == "dict":
        return {_decode(k, arena): _decode(v, arena) for k, v in value["items"]}
    if kind == "array.array":
        return array.array(value["typecode"], _decode(value["data"], arena).tobytes())
    if kind == "path":
        return Path(value["path"])
    if kind == "random":
        rng = random.Random()
        rng.setstate(_decode(value["state"], arena))
        return rng
    if kind == "numpy_generator":
        state = _decode(value["state"], arena)
        if state.get("bit_generator") not in _NUMPY_GENERATORS:
            raise CheckpointError(f"unknown numpy bit generator {state.get('bit_generator')!r} in the checkpoint")
        generator = getattr(np.random, state["bit_generator"])()
        generator.state = state
        return np.random.Generator(generator)
    if kind == "torch_generator":
        import torch

        generator = torch.Generator(device=value["device"])
        generator.set_state(value["state"])
        return generator
    if kind == "object":
        cls = _class(value["class"], Stateful)
        obj = cls.__new__(cls)
        obj.load_state_dict(_decode(value["state"], arena))
        return obj
    if kind == "dataclass":
        cls = _class(value["class"], None)
        obj = cls.__new__(cls)
        for name, v in value["fields"].items():
            object.__setattr__(obj, name, _decode(v, arena))  # frozen dataclasses too
        return obj
    raise CheckpointError(f"unknown entry {kind!r} in the checkpoint (written by another version of giga?)")


def _class(name: str, base: type | None) -> type:
    """The class ``module:qualname``, only from an allowed package, only a dataclass or ``base``."""
    module, _, qualname = name.partition(":")
    if module.split(".")[0] not in _ALLOWED_MODULES:
        raise CheckpointError(f"the checkpoint names the class {name}, outside giga and its allowed plugins")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part, None)
    ok = isinstance(obj, type) and (issubclass(obj, base) if base else dataclasses.is_dataclass(obj))
    if not ok:
        raise CheckpointError(f"the checkpoint names {name}, which is not a giga state class")
    return obj
