"""A third-party giga plugin, as a user would write one: hooks, components, config options."""

from giga.plugins import ComponentSpec, hookimpl


@hookimpl
def giga_config_search_paths():
    return ["pkg://giga_dummy_plugin.conf"]


@hookimpl
def giga_components():
    return [
        ComponentSpec("tracker", "giga_dummy_plugin.components.NoisyGroundTruthTracker",
                      "ground truth with seeded pose noise"),
        ComponentSpec("depth", "giga_dummy_plugin.components.NeedsCudaDepth",
                      "a depth model that is never available here (tests fallbacks)"),
    ]
