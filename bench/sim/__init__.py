"""The deterministic, seeded simulator: sensor models now; motion primitives and the renderer build on it."""
