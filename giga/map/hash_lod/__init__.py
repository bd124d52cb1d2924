"""``map=hash_lod``: GigaSLAM's hierarchical hash level-of-detail map (``map.HashLoDMap``) and its parts:
levels and the LoD mask (``lod``), the anchor decoder (``decoders``), voxel hash tables
(``spatial_hash``), where keyframes add anchors (``insertion``, ``patches``) and anchors paged to disk
(``pages``)."""
