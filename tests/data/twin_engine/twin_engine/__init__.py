"""A test plug-in engine that steps itself: MuJoCo under another name, registered as a third
party would register it (tests/test_scenarios/test_native_plugin.py)."""
