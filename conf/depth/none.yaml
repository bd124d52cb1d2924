# No depth model: the tracker works in its own monocular scale.
