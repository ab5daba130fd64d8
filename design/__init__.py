"""Plants, controllers, the benchmark harness, export and the runtime loop."""
