"""``giga-export``: a run folder's cameras, images and map in the formats other tools read.

``run_views`` gathers what every format needs (the camera, the posed frames with their images, the
map's points); ``colmap``, ``nerfstudio`` and ``splats`` each write one format; ``conventions`` holds
the world frames they can be written in.
"""
