"""Robot modules shipped with taskqp: each ``<name>.yaml`` here is registered under ``taskqp.robots``."""
