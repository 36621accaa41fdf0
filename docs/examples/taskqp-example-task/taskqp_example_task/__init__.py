"""An example third-party taskqp package: it adds the ``relative_position`` task by entry point."""
