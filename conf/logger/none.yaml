# No experiment logger (the run folder and console output are always written).
