"""The scenario file format: the schema and its parsing, the ``[robot]``, ``[native]`` and
``[control]`` tables, ``--set`` overrides, the scenario library and the starter file of
``init-scenario``.  Above the physics (controllers, kernels, plane, task space), below the loops."""
