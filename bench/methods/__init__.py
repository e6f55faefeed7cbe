"""Methods: one module (or small package) per method, registered by name in bench.run.plugins."""
