"""Built-in constraints, one per file; registered through the ``taskqp.constraints`` entry point group."""
