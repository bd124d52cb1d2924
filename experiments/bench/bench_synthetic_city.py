"""Render time per frame of the synthetic city drive, against the synthetic street in the same run.

The long-run benchmarks render tens of thousands of city frames, so a frame must cost about what a
street frame costs although the city has many times its buildings. Each figure is the best pass
over ``--frames`` frames spread along the default drive (colour and depth, as the pipeline loads
them), at 160x48 (the long-run size) and 480x144 (the default); street and city passes alternate
for ``--rounds`` rounds so that a busy machine slows both alike. Also the set-up time of a
20,000-frame drive.

    python experiments/bench/bench_synthetic_city.py [--frames 40] [--rounds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import best_of, report

from giga.data.synthetic import SyntheticStreet
from giga.data.synthetic_city import SyntheticCity

SIZES = ((160, 48), (480, 144))


def ms_per_frame(dataset, n: int) -> float:
    """Milliseconds per frame of one pass over ``n`` distinct frames spread along ``dataset``."""
    raws = np.linspace(1, dataset.n_frames - 1, n).astype(int)
    return 1e3 * best_of(lambda: [dataset.render(int(raw)) for raw in raws], repeat=1) / n


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    figures = {"frames_timed": args.frames, "rounds": args.rounds}
    for w, h in SIZES:
        datasets = SyntheticStreet(width=w, height=h), SyntheticCity(width=w, height=h)  # baseline: default block
        passes = [[ms_per_frame(d, args.frames) for d in datasets] for _ in range(args.rounds)]
        street, city = np.min(passes, axis=0)
        figures |= {f"street_ms_{w}x{h}": round(street, 2), f"city_ms_{w}x{h}": round(city, 2),
                    f"ratio_city_over_street_{w}x{h}": round(city / street, 2)}
    start = time.perf_counter()
    long = SyntheticCity(n_frames=20000, width=160, height=48)
    figures["setup_s_20000_frames"] = round(time.perf_counter() - start, 3)
    figures["km_20000_frames"] = round(long.route_length_m / 1000, 2)
    figures["city_boxes"] = len(long.city.buildings.x0)
    report("synthetic_city", figures)


if __name__ == "__main__":
    main()
