# No renderer: nothing is rasterised (runs with map=none).
