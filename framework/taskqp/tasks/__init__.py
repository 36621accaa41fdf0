"""Built-in tasks, one per file; all registered through the ``taskqp.tasks`` entry point group."""
