"""Growing parameter tensors with their own Adam: append rows, merge rows, update only what was seen.

A SLAM map grows at every keyframe and sees a small part of itself per view. ``torch.optim.Adam``
would need its param groups rebuilt at every growth and steps every row of every tensor, so the
cost of a step grows with the whole map. Here each row-indexed tensor keeps its moments and a step
count per row: new rows start with zero state (as 3DGS densification does), merged rows average
their state, and a step touches only the rows the caller names (gsplat's "selective Adam", with
exact per-row bias correction). A step is transactional: it is computed aside and committed only
when every new value and moment is finite, so a non-finite step leaves parameters and state as
they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from giga.checkpoint import CheckpointError, Stateful


@dataclass
class _Entry:
    value: torch.Tensor  # leaf with requires_grad; rows along dim 0 when ``space`` is set
    lr: float
    space: str | None  # row space ("anchor", "keyframe", ...), None for dense tensors (MLP weights)
    m: torch.Tensor  # first moment, like value
    v: torch.Tensor  # second moment, like value
    t: torch.Tensor  # steps taken: [rows] int64 for row tensors, [] for dense ones
    # Row tensors grow into these (value, m, v, t with spare rows): a map growing by each keyframe
    # would otherwise reallocate all its tensors every time, and the freed blocks of ever larger
    # sizes fragment the heap (the process keeps growing far beyond the map's size).
    buffers: tuple[torch.Tensor, ...] | None = None


#: Rows moved at a time when ``keep`` compacts a buffer in place (the temporary copy's size).
KEEP_BLOCK = 4096


def _leaf(x: torch.Tensor) -> torch.Tensor:
    return x.detach().clone().requires_grad_(True)


class ParamSet(Stateful):
    """Named tensors optimised by Adam (eps 1e-15 by default, as the reference)."""

    def __init__(self, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-15):
        self.betas, self.eps = betas, eps
        self._entries: dict[str, _Entry] = {}
        self.n_steps = 0  # steps committed (refused ones do not count): drives lr schedules

    def add(self, name: str, value: torch.Tensor, lr: float, space: str | None = None) -> None:
        """Register a tensor; a dense leaf that requires grad (a module's parameter) is optimised in
        place, anything else is copied into a new leaf."""
        if space is not None or not (value.is_leaf and value.requires_grad):
            value = _leaf(value)
        t = torch.zeros(len(value) if space else (), dtype=torch.int64, device=value.device)
        self._entries[name] = _Entry(value, lr, space, torch.zeros_like(value), torch.zeros_like(value), t)

    def __getitem__(self, name: str) -> torch.Tensor:
        return self._entries[name].value

    def set_lr(self, name: str, lr: float) -> None:
        self._entries[name].lr = lr

    def zero_grad(self) -> None:
        for e in self._entries.values():
            e.value.grad = None

    # -- growth and merging ------------------------------------------------------------------
    def append(self, name: str, rows: torch.Tensor, state: tuple[torch.Tensor, ...] | None = None) -> None:
        """Add rows with zero Adam state, or with ``state`` = (m, v, t) as ``take`` gave them, into
        spare rows; the buffers grow by half when full."""
        e = self._entries[name]
        rows = rows.to(e.value)
        n, end = len(e.value), len(e.value) + len(rows)
        if e.buffers is None or end > len(e.buffers[0]):
            old = (e.value.detach(), e.m, e.v, e.t)
            capacity = max(end, n + n // 2)
            e.buffers = tuple(torch.empty((capacity, *x.shape[1:]), dtype=x.dtype, device=x.device) for x in old)
            for buffer, x in zip(e.buffers, old, strict=True):
                buffer[:n] = x
        value, m, v, t = e.buffers
        value[n:end] = rows
        if state is None:
            m[n:end], v[n:end], t[n:end] = 0, 0, 0
        else:
            m[n:end], v[n:end], t[n:end] = (x.to(buffer) for x, buffer in zip(state, (m, v, t), strict=True))
        e.value = value[:end].detach().requires_grad_(True)  # a leaf on the buffer's memory
        e.m, e.v, e.t = m[:end], v[:end], t[:end]

    def steps(self, name: str) -> torch.Tensor:
        """[N] Adam steps of each row of ``name`` (the times it was optimised)."""
        return self._entries[name].t

    def names(self, space: str) -> list[str]:
        """The tensors of row space ``space``."""
        return [name for name, e in self._entries.items() if e.space == space]

    def take(self, space: str, idx: torch.Tensor) -> dict[str, tuple[torch.Tensor, ...]]:
        """Rows ``idx`` of every tensor of ``space``: name -> (values, m, v, t), copies (for ``append``)."""
        return {name: tuple(x[idx].detach().clone() for x in (e.value, e.m, e.v, e.t))
                for name, e in self._entries.items() if e.space == space}

    def keep(self, space: str, idx: torch.Tensor) -> None:
        """Keep only rows ``idx`` (in that order) of every tensor of ``space``, with their Adam state.

        Increasing indices (rows leaving, the rest in order) are moved down within the buffers, a
        block at a time: a copy of the whole map beside it would be the run's memory peak, and the
        next ``append`` would have to grow new buffers again.
        """
        increasing = bool(len(idx) < 2 or (idx[1:] > idx[:-1]).all())
        for e in self._entries.values():
            if e.space != space:
                continue
            if e.buffers is None or not increasing:
                e.value, e.buffers = _leaf(e.value.detach()[idx]), None
                e.m, e.v, e.t = e.m[idx].clone(), e.v[idx].clone(), e.t[idx].clone()
                continue
            n = len(idx)
            with torch.no_grad():
                for start in range(0, n, KEEP_BLOCK):  # row i comes from idx[i] >= i: never overwritten first
                    rows = idx[start:start + KEEP_BLOCK]
                    for buffer in e.buffers:
                        buffer[start:start + len(rows)] = buffer[rows]
            value, m, v, t = e.buffers
            e.value = value[:n].detach().requires_grad_(True)
            e.m, e.v, e.t = m[:n], v[:n], t[:n]

    def set_rows(self, name: str, idx: torch.Tensor, rows: torch.Tensor) -> None:
        """Overwrite rows ``idx`` in place, keeping their Adam state (a map moved, not learnt)."""
        with torch.no_grad():
            self._entries[name].value[idx] = rows.to(self._entries[name].value)

    # -- one Adam step -------------------------------------------------------------------------
    def step(self, rows: dict[str, torch.Tensor]) -> bool:
        """Adam on the dense tensors and on the rows ``rows[space]`` (unique int64 indices) of each
        row tensor that has a gradient. Returns False, changing nothing, when the step would make
        any value or moment non-finite."""
        b1, b2 = self.betas
        pending = []
        with torch.no_grad():
            for e in self._entries.values():
                if e.value.grad is None:
                    continue
                idx = rows.get(e.space) if e.space else ...
                if idx is None or (e.space and len(idx) == 0):
                    continue
                g, p = e.value.grad[idx], e.value[idx]
                m = b1 * e.m[idx] + (1 - b1) * g
                v = b2 * e.v[idx] + (1 - b2) * g * g
                t = e.t[idx] + 1
                shape = (-1, *([1] * (p.dim() - 1))) if e.space else ()
                c1 = (1 - b1 ** t.to(p.dtype)).view(shape)
                c2 = (1 - b2 ** t.to(p.dtype)).view(shape)
                p = p - e.lr * (m / c1) / ((v / c2).sqrt() + self.eps)
                pending.append((e, idx, p, m, v, t))
            finite = [torch.isfinite(p).all() & torch.isfinite(v).all() for _, _, p, _, v, _ in pending]
            if finite and not bool(torch.stack(finite).all()):  # one device sync; m is finite when v is
                return False
            for e, idx, p, m, v, t in pending:
                e.value[idx], e.m[idx], e.v[idx], e.t[idx] = p, m, v, t
        self.n_steps += 1
        return True

    def all_finite(self) -> bool:
        return all(bool(torch.isfinite(e.value).all()) for e in self._entries.values())

    # -- checkpoints ----------------------------------------------------------------------------
    def state_dict(self) -> dict:
        entries = {name: {"value": e.value.detach(), "lr": e.lr, "space": e.space, "m": e.m, "v": e.v, "t": e.t}
                   for name, e in self._entries.items()}
        return {"betas": self.betas, "eps": self.eps, "n_steps": self.n_steps, "entries": entries}

    def load_state_dict(self, state: dict) -> None:
        """Values, moments and steps back; a dense tensor (a network's weight) is overwritten in place,
        so that the network keeps optimising the tensor it holds."""
        current = getattr(self, "_entries", {})
        if current and set(current) != set(state["entries"]):
            raise CheckpointError(f"the checkpoint's map parameters {sorted(state['entries'])} are not this map's "
                                  f"{sorted(current)}: resume with the config that wrote it")
        self.betas, self.eps, self.n_steps = tuple(state["betas"]), state["eps"], state["n_steps"]
        entries = {}
        for name, saved in state["entries"].items():
            old = current.get(name)
            device = old.value.device if old is not None else saved["value"].device
            if old is not None and old.space is None:
                with torch.no_grad():
                    old.value.copy_(saved["value"])
                value = old.value
            else:
                value = _leaf(saved["value"].to(device))
            entries[name] = _Entry(value, saved["lr"], saved["space"], *(saved[k].to(device) for k in "mvt"))
        self._entries = entries
