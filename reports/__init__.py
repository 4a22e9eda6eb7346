"""denoc-bench's user-facing side: the CLI, the comparison matrix, reports and the gate."""
