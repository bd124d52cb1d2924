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
import random
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from giga.atomic import replacing
from giga.errors import GigaError

CHECKPOINT = "checkpoint.pt"  # in the run folder
_KIND = "__giga__"
_ALLOWED_MODULES = {"giga"}  # classes are rebuilt only from these packages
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

    def state_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.STATE}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        missing = [name for name in self.STATE if name not in state]
        if missing:
            raise CheckpointError(f"{type(self).__name__}: the checkpoint lacks {missing} (written by another "
                                  "version of giga?): start a new run")
        for name in self.STATE:
            value, current = state[name], getattr(self, name, None)
            if isinstance(current, Stateful) and type(value) is type(current):
                current.load_state_dict(value.state_dict())
            elif _is_tensor(current) and _is_tensor(value):
                setattr(self, name, value.to(current.device))
            else:
                setattr(self, name, value)


def allow_module(package: str) -> None:
    """Let checkpoints rebuild the dataclasses and ``Stateful`` classes of ``package`` (a plugin's)."""
    _ALLOWED_MODULES.add(package)


def save_checkpoint(path: str | Path, tree: Any) -> None:
    """Write ``tree`` to ``path`` whole or not at all."""
    import torch

    encoded = encode(tree)
    with replacing(path) as tmp:
        torch.save(encoded, tmp)


def load_checkpoint(path: str | Path) -> Any:
    import torch

    try:
        raw = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # a cut or foreign file: torch says why in its own words
        raise CheckpointError(f"{path} is not a readable giga checkpoint ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else ''}): start a new run") from None
    return decode(raw)


# -- encoding ---------------------------------------------------------------------------------------
def encode(value: Any, where: str = "state") -> Any:
    """``value`` in the vocabulary ``torch.load(weights_only=True)`` reads."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.ndarray):
        return _array(value, where)
    if isinstance(value, np.generic):
        return {_KIND: "scalar", "array": _array(np.asarray(value), where)}
    if _is_tensor(value):
        return value.detach().cpu().clone()  # a view of a larger buffer would save the whole buffer
    if isinstance(value, list):
        return [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, tuple):
        return {_KIND: "tuple", "items": [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, deque):
        return {_KIND: "deque", "items": [encode(v, where) for v in value], "maxlen": value.maxlen}
    if isinstance(value, (set, frozenset)):
        return {_KIND: "set", "items": [encode(v, where) for v in sorted(value, key=repr)]}
    if isinstance(value, dict):
        if all(isinstance(k, str) and k != _KIND for k in value):
            return {k: encode(v, f"{where}.{k}") for k, v in value.items()}
        return {_KIND: "dict", "items": [[encode(k, where), encode(v, f"{where}[{k!r}]")] for k, v in value.items()]}
    if isinstance(value, array.array):
        return {_KIND: "array.array", "typecode": value.typecode,
                "data": _array(np.frombuffer(value.tobytes(), np.uint8), where)}
    if isinstance(value, Path):
        return {_KIND: "path", "path": str(value)}
    if isinstance(value, random.Random):
        return {_KIND: "random", "state": encode(value.getstate(), where)}
    if isinstance(value, np.random.Generator):
        return {_KIND: "numpy_generator", "state": encode(value.bit_generator.state, where)}
    if type(value).__name__ == "Generator" and type(value).__module__.startswith("torch"):
        return {_KIND: "torch_generator", "state": value.get_state(), "device": str(value.device)}
    if isinstance(value, Stateful):
        return {_KIND: "object", "class": _name(type(value)), "state": encode(value.state_dict(), where)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {_KIND: "dataclass", "class": _name(type(value)),
                "fields": {f.name: encode(getattr(value, f.name), f"{where}.{f.name}")
                           for f in dataclasses.fields(value)}}
    raise CheckpointError(f"{where}: a {type(value).__module__}.{type(value).__qualname__} cannot be saved in a "
                          "checkpoint (make it Stateful, or leave it out of its owner's STATE)")


def _array(a: np.ndarray, where: str):
    import torch

    if a.dtype.hasobject:
        raise CheckpointError(f"{where}: an array of Python objects cannot be saved in a checkpoint")
    raw = np.frombuffer(np.ascontiguousarray(a).tobytes(), np.uint8).copy()
    return {_KIND: "ndarray", "dtype": a.dtype.str, "shape": list(a.shape), "data": torch.from_numpy(raw)}


def _name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _is_tensor(value: Any) -> bool:
    return type(value).__module__.startswith("torch") and hasattr(value, "detach") and hasattr(value, "device")


# -- decoding ---------------------------------------------------------------------------------------
def decode(value: Any) -> Any:
    if isinstance(value, list):
        return [decode(v) for v in value]
    if not isinstance(value, dict):
        return value
    kind = value.get(_KIND)
    if kind is None:
        return {k: decode(v) for k, v in value.items()}
    if kind == "ndarray":
        data = value["data"].numpy().tobytes()
        return np.frombuffer(data, np.dtype(value["dtype"])).reshape(value["shape"]).copy()
    if kind == "scalar":
        return decode(value["array"])[()]
    if kind == "tuple":
        return tuple(decode(v) for v in value["items"])
    if kind == "deque":
        return deque((decode(v) for v in value["items"]), maxlen=value["maxlen"])
    if kind == "set":
        return {decode(v) for v in value["items"]}
    if kind == "dict":
        return {decode(k): decode(v) for k, v in value["items"]}
    if kind == "array.array":
        return array.array(value["typecode"], decode(value["data"]).tobytes())
    if kind == "path":
        return Path(value["path"])
    if kind == "random":
        rng = random.Random()
        rng.setstate(decode(value["state"]))
        return rng
    if kind == "numpy_generator":
        state = decode(value["state"])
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
        obj.load_state_dict(decode(value["state"]))
        return obj
    if kind == "dataclass":
        cls = _class(value["class"], None)
        obj = cls.__new__(cls)
        for name, v in value["fields"].items():
            object.__setattr__(obj, name, decode(v))  # frozen dataclasses too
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
