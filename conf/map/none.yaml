# No map: tracking-only and ablation runs (no rendering, no image metrics).
