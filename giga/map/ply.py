"""Gaussians to and from the standard 3DGS PLY layout that common splat viewers open.

Binary little-endian float32 vertices: x y z, nx ny nz (zeros), f_dc_0..2 (degree-0 SH: (rgb - 0.5)
/ C0), f_rest_* (only at an SH degree above 0, and zeros: giga's colours have no higher bands; some
viewers insist on degree 3's 45), opacity (logit), scale_0..2 (log), rot_0..3 (w x y z, as 3DGS
stores them).
"""

from __future__ import annotations

import numpy as np

from giga.types import Gaussians

SH_C0 = 0.28209479177387814
MAX_SH_DEGREE = 3
_EPS = 1e-6


def fields(sh_degree: int = 0) -> tuple[str, ...]:
    """The vertex properties, in order, of a PLY at ``sh_degree`` (0-3)."""
    if not 0 <= sh_degree <= MAX_SH_DEGREE:
        raise ValueError(f"SH degree must be 0 to {MAX_SH_DEGREE}, got {sh_degree}")
    n_rest = 3 * ((sh_degree + 1) ** 2 - 1)
    return ("x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2",
            *(f"f_rest_{i}" for i in range(n_rest)), "opacity", "scale_0", "scale_1", "scale_2",
            "rot_0", "rot_1", "rot_2", "rot_3")


def save_ply(path: str, gaussians: Gaussians, sh_degree: int = 0) -> None:
    """Write ``gaussians`` to ``path``, with the zero SH bands of ``sh_degree`` when a viewer needs them."""
    def host(t):
        return t.detach().cpu().double().numpy()

    names = fields(sh_degree)
    n = len(gaussians)
    rows = np.zeros((n, len(names)), dtype=np.float32)
    rows[:, 0:3] = host(gaussians.means)
    rows[:, 6:9] = (host(gaussians.colors) - 0.5) / SH_C0
    o = np.clip(host(gaussians.opacities), _EPS, 1.0 - _EPS)
    rest = names.index("opacity")
    rows[:, rest] = np.log(o / (1.0 - o))
    rows[:, rest + 1:rest + 4] = np.log(np.maximum(host(gaussians.scales), 1e-12))
    rows[:, rest + 4:rest + 8] = host(gaussians.quats)
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {n}",
              *(f"property float {f}" for f in names), "end_header"]
    with open(path, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(rows.astype("<f4").tobytes())


def load_ply(path: str, device="cpu") -> Gaussians:
    """Read a 3DGS PLY (any float32 vertex layout that names the fields above) back into Gaussians."""
    import torch

    with open(path, "rb") as fh:
        if fh.readline().strip() != b"ply":
            raise ValueError(f"{path} is not a PLY file")
        names, n = [], 0
        while (line := fh.readline().strip()) != b"end_header":
            if not line:
                raise ValueError(f"{path}: PLY header has no end_header")
            words = line.decode("ascii").split()
            if words[:2] == ["format", "ascii"] or words[:2] == ["format", "binary_big_endian"]:
                raise ValueError(f"{path}: only binary little-endian PLY files are read")
            if words[:2] == ["element", "vertex"]:
                n = int(words[2])
            elif words[0] == "property":
                if words[1] != "float":
                    raise ValueError(f"{path}: vertex property {words[-1]} is {words[1]}, expected float")
                names.append(words[2])
        data = np.frombuffer(fh.read(4 * n * len(names)), dtype="<f4").reshape(n, len(names))
    col = {name: data[:, i].astype(np.float64) for i, name in enumerate(names)}
    missing = [f for f in ("x", "f_dc_0", "opacity", "scale_0", "rot_0") if f not in col]
    if missing:
        raise ValueError(f"{path}: not a 3DGS PLY, missing {', '.join(missing)}")

    def stack(*keys):
        return torch.from_numpy(np.stack([col[k] for k in keys], axis=1)).to(device=device, dtype=torch.float32)

    quats = torch.nn.functional.normalize(stack("rot_0", "rot_1", "rot_2", "rot_3"), dim=1)
    return Gaussians(
        means=stack("x", "y", "z"),
        quats=quats,
        scales=torch.exp(stack("scale_0", "scale_1", "scale_2")),
        opacities=torch.sigmoid(stack("opacity")[:, 0]),
        colors=(stack("f_dc_0", "f_dc_1", "f_dc_2") * SH_C0 + 0.5).clamp(0.0, 1.0),
    )
