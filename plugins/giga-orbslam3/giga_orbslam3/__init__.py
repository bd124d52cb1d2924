"""giga-orbslam3: ORB-SLAM3 monocular as the giga tracker ``tracker=orbslam3``.

Registered through giga's entry point group ``giga`` like any third-party plugin: this module's
hook adds the package's ``conf/`` to Hydra's search path, and ``conf/tracker/orbslam3.yaml`` is
the whole registration.
"""

from giga.plugins import hookimpl


@hookimpl
def giga_config_search_paths():
    return ["pkg://giga_orbslam3.conf"]
