"""taskqp: plugin-based acceleration-resolved task-space QP control."""

__version__ = "0.1.0"
