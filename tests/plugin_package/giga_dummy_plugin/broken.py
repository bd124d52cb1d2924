"""An entry point that fails on import: giga must warn, name it, and keep working."""

raise ImportError("giga_dummy_plugin.broken is broken on purpose")
