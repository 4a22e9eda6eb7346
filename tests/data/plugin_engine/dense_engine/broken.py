"""A plug-in whose import fails, as one with a missing native library would."""

raise ImportError("libdense_native.so: cannot open shared object file (test plug-in)")
