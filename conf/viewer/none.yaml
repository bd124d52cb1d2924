# No live viewer (see viewer=viser; logger=rerun records a run to watch later).
