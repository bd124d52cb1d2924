# A depth model that cannot run without CUDA (from giga-dummy-plugin).
_target_: giga_dummy_plugin.components.NeedsCudaDepth
